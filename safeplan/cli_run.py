"""`safeplan run`: one closed-loop episode, its metrics table, its log and figures."""
from __future__ import annotations

import json

from .cli_common import _figures, _jsonable_metrics, _say
from .output_files import OutputDir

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
