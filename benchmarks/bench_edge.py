"""Cost of the grid-edge guard (issue 10, item 2): the automatic windows' minimum pad and the edge test.

For the predictor settings of the shipped scenarios (misspecified_goal: cells 0.2 / 0.05 m, a 0.6 m/s person
over 3 s; eth_replay: cells 0.3 / 0.08 m, a 1.8 m/s person over 2 s), each predictor is run on the window it
had before (pad as given: `pad` / `margin`) and on today's (at least EDGE_CELLS + 1/2 cells, and for the
Bayesian predictor 2 cells of splatting more), in the same run, with on_edge="mark". Reported per case: the
window's shape, whether the set reached the window's edge (the time, or "-"), the median CPU time
(`time.process_time`, all threads) of `predict`, and the median CPU time of the edge test alone.

    python benchmarks/bench_edge.py [--json] [--repeats 5]
"""
from __future__ import annotations

import math
import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser  # noqa: E402

import reach  # noqa: E402
from reach import bafrs, bayes, frs  # noqa: E402
from reach.bayes import mass_threshold  # noqa: E402

GOALS = reach.GoalDirectedHuman([(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=math.pi / 4)
ETH = reach.RationalIrrationalHuman(sigma=0.35, speed=1.8, nominal_heading=0.0)
CASES = [  # (label, human, belief, horizon s, kind, options)
    ("misspecified_goal", GOALS, (0.5, 0.5), 3.0, "bafrs", dict(delta=0.2, cell=0.2, belief_cells=21, r0=0.15)),
    ("misspecified_goal", GOALS, (0.5, 0.5), 3.0, "frs", dict(cell=0.2, r0=0.15)),
    ("misspecified_goal", GOALS, (0.5, 0.5), 3.0, "bayes", dict(cell=0.05, initial_radius=0.15)),
    ("eth_replay", ETH, (0.8, 0.2), 2.0, "bafrs", dict(delta=0.05, cell=0.3, belief_cells=21, r0=0.22)),
    ("eth_replay", ETH, (0.8, 0.2), 2.0, "frs", dict(cell=0.3, r0=0.22)),
    ("eth_replay", ETH, (0.8, 0.2), 2.0, "bayes", dict(cell=0.08, initial_radius=0.22)),
]
MODULES = (bafrs, bayes, frs)


def make(human, kind, options):
    if kind == "bafrs":
        return reach.BAFRSPredictor(human, on_edge="mark", **options)
    if kind == "bayes":
        return reach.BayesPredictor(human, on_edge="mark", **options)
    return reach.FullFRSPredictor(human.speed, on_edge="mark", **options)


def cpu_median(fn, repeats):
    fn()
    times = []
    for _ in range(repeats):
        c0 = time.process_time()
        fn()
        times.append(time.process_time() - c0)
    return statistics.median(times)


def edge_test(pred, kind, belief, times):
    """The edge test on the last prediction's values (what `predict` adds)."""
    if kind == "bayes":
        grid, probs, _, _ = pred._distribution((0.0, 0.0), belief, times)
        eps = np.array([mass_threshold(p, pred.mass) for p in probs])
        values = eps[:, None, None] - probs
        return lambda: reach.Occupancy.first_edge_time(grid, times, values)
    sol = pred.last_solution
    return lambda: reach.Occupancy.first_edge_time(sol.grid, times, sol.values)


def run_case(label, human, belief, horizon, kind, options, repeats, old):
    times = np.linspace(0.0, horizon, int(round(horizon / 0.25)) + 1)
    saved = [m.window_pad for m in MODULES]
    if old:
        for m in MODULES:
            m.window_pad = lambda pad, cell, spread=0.0: float(pad)
    try:
        pred = make(human, kind, options)
        occ = pred.predict((0.0, 0.0), belief, times)
        shape = (pred.last_solution.grid.shape if kind != "bayes"
                 else pred._grid_for(np.zeros(2), horizon).shape)
        t_predict = cpu_median(lambda: pred.predict((0.0, 0.0), belief, times), repeats)
        t_edge = cpu_median(edge_test(pred, kind, belief, times), repeats)
    finally:
        for m, w in zip(MODULES, saved):
            m.window_pad = w
    return {"scenario": label, "predictor": kind, "window": "before" if old else "now",
            "shape": "x".join(map(str, shape)),
            "reaches_edge_at_s": "-" if occ.truncated_from is None else f"{occ.truncated_from:g}",
            "predict_cpu_s": t_predict, "edge_test_cpu_s": t_edge}


def main():
    args = parser(__doc__.splitlines()[0]).parse_args()
    rows = []
    for case in CASES:
        for old in (True, False):
            rows.append(run_case(*case, args.repeats, old))
    emit("grid-edge guard", rows, args.json, {"repeats": args.repeats, "edge_cells": reach.grid_edges.EDGE_CELLS})


if __name__ == "__main__":
    main()
