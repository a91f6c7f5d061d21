"""Refinement study behind the BA-FRS defaults: belief resolution and initial belief interval (issue 3).

For the paper's two-goal example (sigma pi/4, speed 0.6 m/s, horizon 1.5 s), each configuration's occupancy
is compared with a reference computed on 161 belief cells with the thin interval +-0.1: the area of the
reference that the configuration misses (worst over time) and how far the reference's final set sticks out
of it (m). Also the share of Monte-Carlo δ-likely paths' points inside (reach.sample_delta_likely_paths).

    python benchmarks/study_bafrs_resolution.py [--json] [--quick]
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np
import shapely

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs  # noqa: E402

import reach  # noqa: E402

TIMES = np.linspace(0.0, 1.5, 16)


def sticks_out(ref, occ) -> float:
    geoms = getattr(ref, "geoms", [ref])
    pts = np.vstack([np.asarray(g.exterior.coords) for g in geoms])
    return float(shapely.distance(occ, shapely.points(pts)).max())


def main(argv=None):
    ap = parser(__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one case (prior 0.8, δ 0.2) and fewer configurations")
    args = ap.parse_args(argv)
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    cases = [(0.8, 0.2)] if args.quick else [(0.9, 0.2), (0.8, 0.05), (0.5, 0.1)]
    configs = [(41, 0.1), (41, 0.2), (81, 0.1)] if args.quick else [(21, 0.1), (41, 0.1), (41, 0.15), (41, 0.2),
                                                                    (61, 0.15), (81, 0.1), (81, 0.2)]
    rows = []
    rng = np.random.default_rng(0)
    for prior, delta in cases:
        belief = (prior, 1 - prior)
        ref = reach.BAFRSPredictor(human, delta=delta, belief_cells=161, belief_halfwidth=0.1).predict(
            (0.0, 0.0), belief, TIMES)
        paths = reach.sample_delta_likely_paths(human, (0.0, 0.0), belief, TIMES, delta, n=400, rng=rng)
        pos = paths[0] if isinstance(paths, tuple) else paths
        for nb, hw in configs:
            pred = reach.BAFRSPredictor(human, delta=delta, belief_cells=nb, belief_halfwidth=hw)
            t0 = time.perf_counter()
            occ = pred.predict((0.0, 0.0), belief, TIMES)
            wall = time.perf_counter() - t0
            inside = np.mean([occ.contains(pos[:, k], t) for k, t in enumerate(TIMES)])
            rows.append({
                "prior": prior, "delta": delta, "belief_cells": nb, "interval": hw,
                "missed_ref_area_m2": max(ref.sets[k].difference(occ.sets[k]).area for k in range(len(TIMES))),
                "ref_sticks_out_m": sticks_out(ref.sets[-1], occ.sets[-1]),
                "mc_inside": float(inside),
                "area_T_m2": float(occ.sets[-1].area), "ref_area_T_m2": float(ref.sets[-1].area),
                "wall_s": wall,
            })
    emit("BA-FRS belief resolution and interval vs a 161-cell reference", rows, args.json,
         meta={"xy_cell_m": 0.1, "margin_m": 0.1, "horizon_s": 1.5})
    write_docs(args, "study_bafrs_resolution")


if __name__ == "__main__":
    main()
