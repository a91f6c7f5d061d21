"""Benchmark of one closed-loop step (predict every person, then plan) on a scenario (issue 6).

Two measurements per predictor and planner:
- in the loop: one whole episode of the scenario; per step the summed prediction wall time (split into the
  predictor's own timing keys: grid/system setup, solve, contour), the plan's wall time, and their sum; the
  median and the max over the steps (the first step, which pays for Numba loading and the NLP's first solve,
  is reported separately as `first_step_s`);
- one fixed step: at the episode's step where the robot was closest to a person (the hardest plan), the same
  prediction and plan repeated `--repeats` times (`_common.median_time`; the planner keeps its warm start).
The target: a median step of at most 0.5 s on the default scenario, so the robot can replan at 2 Hz.

    python benchmarks/bench_closed_loop.py [--scenario misspecified_goal] [--predictors bafrs bayes frs]
                                           [--planners nlp spline] [--seed 0] [--repeats 5] [--json]
"""
from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, median_time, parser, write_docs  # noqa: E402

from safeplan import load_scenario, simulate  # noqa: E402
from safeplan.simulate import build_planner, build_predictor  # noqa: E402


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def fixed_step(sc, predictor_kind, planner_kind, episode, repeats):
    """Repeat the prediction(s) and plan of the episode's step closest to a person: (median s, split)."""
    best, k_best = np.inf, 0
    for k, s in enumerate(episode.steps):
        for hs in s.humans:
            if hs.observed is not None:
                d = float(np.hypot(*(np.asarray(hs.observed) - np.asarray(s.robot_state[:2]))))
                if d < best:
                    best, k_best = d, k
    step = episode.steps[k_best]
    models = [h.model.build() for h in sc.humans]
    preds = [build_predictor(sc.predictor, m, predictor_kind) for m in models]
    planner = build_planner(sc, planner_kind)
    times = sc.predictor.times(step.t, min(sc.predictor.horizon_for(planner_kind), planner.horizon))
    obstacles = sc.world.geometries()
    split = {"predict": [], "plan": []}

    def once():
        t0 = time.perf_counter()
        occs = []
        for p, h, hs in zip(preds, sc.humans, step.humans):
            if hs.observed is not None and hs.occupancy is not None:
                occs.append(p.predict(hs.observed, hs.belief, times).buffer(h.radius))
        t1 = time.perf_counter()
        plan = planner.plan(step.robot_state, sc.robot.goal, obstacles=obstacles, humans=occs, t0=step.t)
        t2 = time.perf_counter()
        split["predict"].append(t1 - t0)
        split["plan"].append(t2 - t1)
        return plan

    med, _, _ = median_time(once, repeats)
    n = repeats
    return med, _median(split["predict"][-n:]), _median(split["plan"][-n:]), step.t, best


def main(argv=None):
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--scenario", default="misspecified_goal")
    p.add_argument("--predictors", nargs="+", default=["bafrs", "bayes", "frs"])
    p.add_argument("--planners", nargs="+", default=["nlp", "spline"])
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    sc = load_scenario(args.scenario)
    rows = []
    for planner in args.planners:
        for predictor in args.predictors:
            ep = simulate(sc, predictor=predictor, planner=planner, seed=args.seed)
            steps = ep.steps[1:] if len(ep.steps) > 1 else ep.steps
            pred_t = [s.predict_time for s in steps]
            plan_t = [s.plan_time for s in steps]
            step_t = [s.step_time for s in steps]
            keys = sorted({k for s in steps for h in s.humans for k in h.timing if k in ("setup", "solve", "contour")})
            split = {k: _median([sum(h.timing.get(k, 0.0) for h in s.humans) for s in steps]) for k in keys}
            med_fixed, pred_fixed, plan_fixed, t_fixed, d_fixed = fixed_step(sc, predictor, planner, ep, args.repeats)
            row = {"predictor": predictor, "planner": planner, "steps": len(ep.steps),
                   "step_median_s": _median(step_t), "step_max_s": max(step_t) if step_t else float("nan"),
                   "predict_median_s": _median(pred_t), "plan_median_s": _median(plan_t)}
            row.update({f"predict_{k}_s": v for k, v in split.items()})
            row.update({"first_step_s": ep.steps[0].step_time, "fixed_step_median_s": med_fixed,
                        "fixed_predict_s": pred_fixed, "fixed_plan_s": plan_fixed, "fixed_step_t": t_fixed})
            for k in ("predict_setup_s", "predict_solve_s", "predict_contour_s"):
                row.setdefault(k, float("nan"))
            rows.append(row)
    cols = ["predictor", "planner", "steps", "step_median_s", "step_max_s", "predict_median_s", "predict_setup_s",
            "predict_solve_s", "predict_contour_s", "plan_median_s", "first_step_s", "fixed_step_median_s",
            "fixed_predict_s", "fixed_plan_s", "fixed_step_t"]
    rows = [{c: r.get(c) for c in cols} for r in rows]
    pc = sc.predictor
    emit(f"closed-loop step on {sc.name}", rows, args.json,
         meta={"horizon_s": dict(pc.horizons) or pc.horizon, "step_s": pc.step, "bafrs": pc.kwargs("bafrs"),
               "planner_horizon_s": sc.planner.horizon, "replan_s": sc.planner.replan, "seed": args.seed,
               "cpus": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2)})
    write_docs(args, "bench_closed_loop")


if __name__ == "__main__":
    main()
