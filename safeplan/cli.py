"""The `safeplan` command line (also `python -m safeplan`).

    safeplan demo [--out out]                     the paper's misspecified-goal case, the three predictors
    safeplan run [SCENARIO] [--predictor bafrs|bayes|frs] [--planner nlp|spline] [--seed N] [--out DIR]
                 [--animate] [--json]             one closed-loop episode: metrics table, trajectory figure
    safeplan compare SCENARIO [--seeds N]         every predictor with every planner, one table
    safeplan list                                 the shipped scenarios
    safeplan check FILE...                        validate scenario files
    safeplan calibrate --train SCENE... --out cal.toml   calibrate a predictor on ETH/UCY (coverage 1 - alpha)
    safeplan evaluate-prediction --cal cal.toml --test biwi_eth   its coverage and area on a test scene

Files are never overwritten unless safeplan wrote them itself and they are unchanged since (it keeps a list
with checksums, `.safeplan-files.json`, in the output folder), or --force is given.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from .errors import SafeplanError
from .output_files import MANIFEST, CLIError, OutputDir  # noqa: F401 - MANIFEST, CLIError: part of this module's API
from .sweep import add_sweep_parser, sigterm_as_interrupt
from .sweep.command import exit_quietly_on_broken_pipe
from .sweep.options import nonnegative_int, positive_float, positive_int

EPILOG_RUN = """examples:
  safeplan run                                  the default scenario (misspecified_goal), its predictor and planner
  safeplan run crossing --predictor bayes --planner spline --seed 3
  safeplan run scenarios/two_goals.toml --out results/two_goals --animate
  safeplan run irrational --json > metrics.json

SCENARIO is a path to a .toml file or the name of a shipped one (`safeplan list`).
Written to --out (default out/<scenario>-<predictor>-<planner>-s<seed>): metrics.json, metrics.md,
trajectory.png, predictions.png, episode.json (the full log; reload with safeplan.Episode.load), and with
--animate animation.gif.
"""

EPILOG_COMPARE = """examples:
  safeplan compare misspecified_goal                     3 predictors x 2 planners, seed 0
  safeplan compare misspecified_goal --seeds 5 --jobs 2  5 seeds each, two processes
  safeplan compare crossing --predictors bafrs frs --planners nlp --json

The table has one row per predictor and planner: the mean over seeds of each metric, and the collision
and success counts.
"""


# -- helpers ---------------------------------------------------------------------------------------------------

def _say(msg: str, quiet: bool = False):
    if not quiet:
        print(msg, file=sys.stderr)


def _jsonable_metrics(m: dict) -> dict:
    def fix(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        return v
    return fix(m)


def _figures(episode, out: OutputDir, animate: bool, names: dict) -> list:
    import matplotlib
    matplotlib.use("Agg", force=False)
    from . import plots
    written = []
    written.append(plots.save_figure(plots.plot_episode(episode).figure, out.file(names["trajectory"])))
    if any(h.occupancy is not None for s in episode.steps for h in s.humans):
        written.append(plots.save_figure(plots.plot_predictions(episode), out.file(names["predictions"])))
    if animate:
        p = out.file(names["animation"])
        plots.animate_episode(episode, p)
        written.append(p)
    return written


# -- commands ------------------------------------------------------------------------------------------------------

def cmd_run(args) -> int:
    from .metrics import compute_metrics, transpose_table
    from .scenario import DEFAULT_SCENARIO, load_scenario
    from .simulate import simulate
    sc = load_scenario(args.scenario or DEFAULT_SCENARIO)
    sc = sc.with_options(predictor=args.predictor, planner=args.planner, seed=args.seed, duration=args.duration)
    out_path = args.out or f"out/{sc.name}-{sc.predictor.kind}-{sc.planner.kind}-s{sc.run.seed}"
    out = OutputDir(out_path, args.force)
    ep_name = "episode." + args.format
    names = {"trajectory": "trajectory.png", "predictions": "predictions.png", "animation": "animation.gif"}
    files = ["metrics.json", "metrics.md", ep_name, names["trajectory"], names["predictions"]]
    if args.animate:
        files.append(names["animation"])
    out.claim(files)
    _say(f"safeplan: {sc.name} ({sc.source}) with {sc.predictor.kind} + {sc.planner.kind}, seed {sc.run.seed}, "
         f"up to {sc.run.duration:g} s", args.json)
    ep = simulate(sc, progress=not args.no_progress)
    m = compute_metrics(ep)
    m = {"scenario": sc.name, "predictor": ep.predictor, "planner": ep.planner, "seed": ep.seed, **m}
    m = _jsonable_metrics(m)
    written = [ep.save(out.file(ep_name))]
    out.file("metrics.json").write_text(json.dumps(m, indent=2))
    table = transpose_table([m], [ep.label])
    out.file("metrics.md").write_text(f"# {sc.name}: {ep.label}, seed {ep.seed}\n\n{table}\n")
    written += [out.file("metrics.json"), out.file("metrics.md")]
    written += _figures(ep, out, args.animate, names)
    out.record(*written)
    if args.json:
        print(json.dumps(m))
    else:
        print(f"{sc.name}: {ep.label}, seed {ep.seed}: {ep.outcome['end_reason']} at {ep.outcome['end_time']:.2f} s")
        print(table)
    _say("wrote " + ", ".join(str(p) for p in written), args.json)
    return 0


def _aggregate(results, predictors, planners) -> list:
    import numpy as np
    from .metrics import METRICS
    rows = []
    for plan in planners:
        for pred in predictors:
            ms = [m for (p, q, _), m in results.items() if p == pred and q == plan]
            if not ms:
                continue
            row = {"label": f"{pred} + {plan}", "predictor": pred, "planner": plan, "episodes": len(ms)}
            for name, _ in METRICS:
                vals = [m[name] for m in ms if m.get(name) is not None]
                if name in ("success", "collision", "reached_goal"):
                    row[name] = f"{sum(bool(v) for v in vals)}/{len(ms)}"
                elif vals:
                    row[name] = float(np.mean(vals)) if name not in ("planning_time_max", "prediction_time_max",
                                                                    "step_time_max") else float(np.max(vals))
                else:
                    row[name] = None
            rows.append(row)
    return rows


def compare_sweep(scenario, predictors, planners, seeds, duration=None):
    """The sweep of `safeplan compare`: one scenario (a shipped name or a file), every predictor with every
    planner and seed, optionally a duration."""
    from .scenario import find_scenario
    from .sweep import sweep_from_dict
    path = find_scenario(scenario)
    raw = {"name": Path(path).stem, "scenarios": [{"file": str(Path(path).resolve())}],
           "axes": {"predictor": list(predictors), "planner": list(planners), "seed": list(seeds)}}
    if duration is not None:
        raw["set"] = {"run.duration": float(duration)}
    return sweep_from_dict(raw, source=f"safeplan compare {scenario}", base=Path(path).parent)


def cmd_compare(args) -> int:
    from .metrics import METRICS, format_table
    from .sweep import collect_rows
    seeds = list(range(args.seed, args.seed + args.seeds))
    sweep = compare_sweep(args.scenario, args.predictors, args.planners, seeds, args.duration)
    name = next(iter(sweep.scenarios))     # the scenario's name
    out = None
    if args.out:
        out = OutputDir(args.out, args.force)
        out.claim(["compare.json", "compare.md"] + [f"comparison_{q}.png" for q in args.planners])
    _say(f"safeplan compare: {name}, predictors {args.predictors} x planners {args.planners} x seeds {seeds}",
         args.json)
    rows_of = collect_rows(sweep, workers=args.jobs, progress=not args.no_progress,
                           keep=lambda e: out is not None and e.seed == seeds[0])
    failed = [r for r in rows_of if r.get("status") != "ok"]
    for r in failed:
        _say(f"safeplan compare: {r['predictor']} + {r['planner']}, seed {r['seed']} failed: {r.get('error')}")
    results = {(r["predictor"], r["planner"], r["seed"]): {m: r.get(m) for m, _ in METRICS}
               for r in rows_of if r.get("status") == "ok"}
    from .episode import Episode
    episodes = {(r["predictor"], r["planner"], r["seed"]): Episode.from_dict(r["_episode"])
                for r in rows_of if r.get("_episode")}
    rows = _aggregate(results, args.predictors, args.planners)
    cols = ["label", "episodes", "success", "collision", "time_to_goal", "path_length", "min_distance",
            "time_in_personal_space", "jerk", "step_time_mean", "step_time_max", "coverage", "conservativeness"]
    table = format_table(rows, cols) if rows else "(no episode finished)"
    per_episode = [{"predictor": k[0], "planner": k[1], "seed": k[2], **_jsonable_metrics(m)}
                   for k, m in sorted(results.items())]
    if args.json:
        print(json.dumps({"scenario": name, "seeds": seeds, "rows": _jsonable_metrics({"r": rows})["r"],
                          "episodes": per_episode}))
    else:
        print(f"{name}: mean over seeds {seeds} (success and collision: counts; *_max: the max)")
        print(table)
    if out is not None:
        import matplotlib
        matplotlib.use("Agg", force=False)
        from . import plots
        written = [out.file("compare.json"), out.file("compare.md")]
        out.file("compare.json").write_text(json.dumps({"scenario": name, "seeds": seeds,
                                                         "rows": rows, "episodes": per_episode}, indent=1))
        out.file("compare.md").write_text(f"# {name}\n\nmean over seeds {seeds}\n\n{table}\n")
        for q in args.planners:
            eps = [episodes[(p, q, seeds[0])] for p in args.predictors if episodes.get((p, q, seeds[0]))]
            if eps:
                written.append(plots.save_figure(plots.plot_comparison(eps), out.file(f"comparison_{q}.png")))
        out.record(*written)
        _say("wrote " + ", ".join(str(p) for p in written), args.json)
    return 1 if failed else 0


DEMO_TEXT = """
What you are looking at (the paper's "misspecified goal" case, ICRA 2020 section IV):
the robot (blue) drives from (3, 0) to the star at (-2, 0). It models the person (orange) as walking to one of
the two red crosses, but the person really walks straight between them to (2, 0). Each row of the table is one
predictor used by the same planner:
  bafrs  the belief-augmented FRS: every heading that is delta-likely under the robot's belief;
  bayes  the Bayesian 95 % set of the person's position under that belief;
  frs    the full forward reachable set: every heading at the model's top speed, the biggest sets.
"""


def demo_findings(predictors, metrics) -> str:
    """What each predictor's episode measured, one line each, from its metrics dict: coverage (share of the
    person's true future positions inside the predicted sets), the smallest clearance between the robot's and
    the people's disks (m), and how the episode ended."""
    def number(v, fmt):
        return "-" if v is None else format(v, fmt)
    lines = ["What this run measured:"]
    for p, m in zip(predictors, metrics):
        if m.get("collision"):
            ending = "collided with a person"
        elif m.get("reached_goal"):
            ending = f"reached the goal in {number(m.get('time_to_goal'), '.1f')} s"
        else:
            ending = "did not reach the goal"
        lines.append(f"  {p:<6} coverage {number(m.get('coverage'), '.2f')}, smallest clearance "
                     f"{number(m.get('min_clearance'), '.2f')} m, {ending}")
    return "\n".join(lines) + "\n"


def cmd_demo(args) -> int:
    from .metrics import compute_metrics, transpose_table
    from .scenario import DEFAULT_SCENARIO, load_scenario
    from .simulate import simulate
    sc = load_scenario(DEFAULT_SCENARIO).with_options(duration=args.duration)
    out = OutputDir(args.out, args.force)
    preds = ["bafrs", "bayes", "frs"]
    files = ["metrics.md", "metrics.json", "trajectory.png", "comparison.png", "predictions.png",
             "episode.json"] + ([] if args.no_animate else ["animation.gif"])
    out.claim(files)
    print(f"safeplan demo: {sc.name} ({sc.source}), planner {sc.planner.kind}, seed {sc.run.seed}")
    eps = []
    t0 = time.perf_counter()
    for p in preds:
        print(f"  running {p} + {sc.planner.kind} ...", flush=True)
        eps.append(simulate(sc, predictor=p, progress=not args.no_progress))
    ms = [_jsonable_metrics(compute_metrics(e)) for e in eps]
    table = transpose_table(ms, [e.label for e in eps])
    import matplotlib
    matplotlib.use("Agg", force=False)
    from . import plots
    written = [eps[0].save(out.file("episode.json"))]
    out.file("metrics.json").write_text(json.dumps({e.predictor: m for e, m in zip(eps, ms)}, indent=2))
    findings = demo_findings(preds, ms)
    out.file("metrics.md").write_text(f"# {sc.name}, planner {sc.planner.kind}, seed {sc.run.seed}\n\n{table}\n"
                                      f"{DEMO_TEXT}\n{findings}")
    written += [out.file("metrics.json"), out.file("metrics.md")]
    written.append(plots.save_figure(plots.plot_episode(eps[0]).figure, out.file("trajectory.png")))
    written.append(plots.save_figure(plots.plot_comparison(eps), out.file("comparison.png")))
    written.append(plots.save_figure(plots.plot_predictions(eps[0]), out.file("predictions.png")))
    if not args.no_animate:
        plots.animate_episode(eps[0], out.file("animation.gif"))
        written.append(out.file("animation.gif"))
    out.record(*written)
    print()
    print(table)
    print(DEMO_TEXT)
    print(findings)
    print(f"wrote (in {time.perf_counter() - t0:.0f} s): " + ", ".join(str(p) for p in written))
    print("next: `safeplan run --help`, `safeplan compare misspecified_goal`, notebooks/closed_loop_misspecified_goal.ipynb")
    return 0


def cmd_list(args) -> int:
    from .scenario import SCENARIO_DIR, list_scenarios, load_scenario
    print(f"shipped scenarios ({SCENARIO_DIR}):")
    for n in list_scenarios():
        try:
            s = load_scenario(n)
            print(f"  {n:<20} {s.description}")
        except SafeplanError as exc:
            print(f"  {n:<20} (invalid: {exc})")
    return 0


def _is_sweep_file(name: str) -> bool:
    """Whether `name` is a sweep file (a path whose TOML has `axes`, `recorded` or a `scenarios` list at the top and
    no `world`), or the name of a shipped sweep that is not a shipped scenario."""
    import tomllib
    from .scenario import list_scenarios
    from .sweep.load import find_sweep
    p = Path(name)
    if not p.is_file():
        if name in list_scenarios() or name.removesuffix(".toml") in list_scenarios():
            return False
        try:
            p = find_sweep(name)
        except SafeplanError:
            return False
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False     # the scenario reader reports what is wrong with it
    return "world" not in raw and ("axes" in raw or "recorded" in raw or isinstance(raw.get("scenarios"), list))


def cmd_check(args) -> int:
    from .scenario import check_scenario
    from .sweep import load_sweep
    bad = 0
    for f in args.files:
        try:
            if _is_sweep_file(f):
                sw = load_sweep(f)  # builds and validates every scenario with every episode's overrides
                print(f"{sw.path}: ok (sweep {sw.name!r}: {len(sw)} episodes, {len(sw.scenarios)} scenarios)")
                continue
            s = check_scenario(f)   # also builds every predictor, planner and person, as `run` would
            print(f"{s.source}: ok ({len(s.humans)} humans, {len(s.world.obstacles)} obstacles, "
                  f"{s.predictor.kind} + {s.planner.kind})")
        except SafeplanError as exc:
            print(f"error: {exc}", file=sys.stderr)
            bad += 1
    return 1 if bad else 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="safeplan",
        description="Closed-loop simulation of a Dubins-car robot planning around people predicted by "
                    "Hamilton-Jacobi reachability (BA-FRS), a Bayesian predictor or the full FRS.",
        epilog="Start with `safeplan demo`; then `safeplan run --help`. Scenario files: the README, section 'Scenario files'.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    d = sub.add_parser("demo", help="run the paper's misspecified-goal case with the three predictors",
                       description="Run the default scenario (misspecified_goal) closed loop with the BA-FRS, the "
                                   "Bayesian predictor and the full FRS; write the metrics table, the trajectory "
                                   "figures and an animation.")
    d.add_argument("--out", default="out", help="output folder (default: out)")
    d.add_argument("--force", action="store_true", help="overwrite existing files of the same names")
    d.add_argument("--no-animate", action="store_true", help="skip the GIF (saves ~10 s)")
    d.add_argument("--duration", type=positive_float, help="shorten the episodes (s, > 0) for a quick look")
    d.add_argument("--no-progress", action="store_true", help="no progress bars")
    d.set_defaults(func=cmd_demo)

    r = sub.add_parser("run", help="run one closed-loop episode", epilog=EPILOG_RUN,
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Run one closed-loop episode and report its metrics.")
    r.add_argument("scenario", nargs="?", default=None,
                   help="scenario file or shipped name (default: misspecified_goal)")
    r.add_argument("--predictor", choices=["bafrs", "bayes", "frs"], help="override the scenario's predictor")
    r.add_argument("--planner", choices=["nlp", "spline"], help="override the scenario's planner")
    r.add_argument("--seed", type=nonnegative_int, help="override the scenario's seed (>= 0; the simulated people's "
                   "randomness)")
    r.add_argument("--duration", type=positive_float, help="override the scenario's duration (s, > 0)")
    r.add_argument("--out", help="output folder (default: out/<scenario>-<predictor>-<planner>-s<seed>)")
    r.add_argument("--animate", action="store_true", help="also write animation.gif")
    r.add_argument("--json", action="store_true", help="print one JSON object of the metrics (and nothing else "
                                                       "on stdout)")
    r.add_argument("--format", choices=["json", "npz"], default="json", help="episode log format (default json)")
    r.add_argument("--force", action="store_true", help="overwrite existing files of the same names")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    c = sub.add_parser("compare", help="every predictor with every planner on one scenario, one table",
                       epilog=EPILOG_COMPARE, formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Run every predictor with every planner (and several seeds) on a scenario.")
    c.add_argument("scenario", help="scenario file or shipped name")
    c.add_argument("--predictors", nargs="+", choices=["bafrs", "bayes", "frs"], default=["bafrs", "bayes", "frs"],
                   help="the predictors compared (default: all three)")
    c.add_argument("--planners", nargs="+", choices=["nlp", "spline"], default=["nlp", "spline"],
                   help="the planners compared (default: both)")
    c.add_argument("--seeds", type=positive_int, default=1, help="number of seeds, at least 1 (default 1)")
    c.add_argument("--seed", type=nonnegative_int, default=0, help="first seed, >= 0 (default 0)")
    c.add_argument("--duration", type=positive_float, help="override the scenario's duration (s, > 0)")
    c.add_argument("--jobs", type=positive_int, default=1, help="worker processes, at least 1 (default 1: in this "
                   "process)")
    c.add_argument("--out", help="also write compare.json, compare.md and one figure per planner here")
    c.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    c.add_argument("--force", action="store_true", help="overwrite existing files of the same names")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_compare)

    ls = sub.add_parser("list", help="list the shipped scenarios")
    ls.set_defaults(func=cmd_list)
    ck = sub.add_parser("check", help="validate scenario and sweep files")
    ck.add_argument("files", nargs="+", help="scenario or sweep files, or shipped names")
    ck.set_defaults(func=cmd_check)
    add_sweep_parser(sub)
    from .evaluation import add_calibrate_parser, add_evaluate_parser
    add_calibrate_parser(sub)
    add_evaluate_parser(sub)
    return p


def main(argv=None) -> int:
    """The `safeplan` command: returns the exit status (0 ok, 1 some episode failed, 2 bad input or usage,
    130 interrupted by SIGINT or SIGTERM)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        print("safeplan: error: a COMMAND is required", file=sys.stderr)
        return 2
    try:
        with sigterm_as_interrupt():
            code = int(args.func(args) or 0)
            sys.stdout.flush()
        return code
    except BrokenPipeError:       # `safeplan ... | head`: the reader left; not an error of ours
        return exit_quietly_on_broken_pipe()
    except SafeplanError as exc:
        print(f"safeplan: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("safeplan: interrupted", file=sys.stderr)
        return 130
