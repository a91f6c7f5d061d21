"""`safeplan compare`: every predictor with every planner (and several seeds) on one scenario, one table."""
from __future__ import annotations

import json
from pathlib import Path

from .cli_common import _jsonable_metrics, _say
from .output_files import OutputDir

EPILOG_COMPARE = """examples:
  safeplan compare misspecified_goal                     3 predictors x 2 planners, seed 0
  safeplan compare misspecified_goal --seeds 5 --jobs 2  5 seeds each, two processes
  safeplan compare crossing --predictors bafrs frs --planners nlp --json

The table has one row per predictor and planner: the mean over seeds of each metric, and the collision
and success counts.
"""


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
