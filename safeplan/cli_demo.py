"""`safeplan demo`: the paper's misspecified-goal case with the three predictors, explained."""
from __future__ import annotations

import json
import time

from .cli_common import _jsonable_metrics
from .output_files import OutputDir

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
