"""Refinement study behind the BA-FRS defaults: belief resolution and initial belief interval (issue 3).

For the paper's two-goal example (sigma pi/4, speed 0.6 m/s, horizon 1.5 s), each configuration's occupancy
is compared with a reference computed on 161 belief cells with the thin interval +-0.1: the area of the
reference that the configuration misses (worst over time) and how far the reference's final set sticks out
of it (m). Also the share of Monte-Carlo δ-likely paths' points inside (reach.sample_delta_likely_paths).

    python benchmarks/study_bafrs_resolution.py [--json] [--quick]
    python benchmarks/study_bafrs_resolution.py --tightness [--json] [--quick]

With --tightness: the occupancy area of the predictor's configurations on the tightness case (goals (2.5, 1) and
(2.5, -2), sigma pi/5, speed 0.6 m/s, δ 0.15, prior (0.7, 0.3), 1.2 s) against converged raw references (margin
0, finest xy cell and belief resolution with the thinnest belief interval), with the references' own
convergence (area and symmetric difference to the next coarser one).
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np
import shapely

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs

import reach

TIMES = np.linspace(0.0, 1.5, 16)


def sticks_out(ref, occ) -> float:
    geoms = getattr(ref, "geoms", [ref])
    pts = np.vstack([np.asarray(g.exterior.coords) for g in geoms])
    return float(shapely.distance(occ, shapely.points(pts)).max())


TIGHT_TIMES = np.linspace(0.0, 1.2, 13)


def tightness_human():
    return reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6, sigma=np.pi / 5)


def tightness_case(cell, belief_cells, halfwidth, band=8, clip=True, margin=None, pad=0.3, band_edges="extrapolate"):
    """The tightness case's (occupancy, raw set at T, CPU seconds) for one configuration."""
    pred = reach.BAFRSPredictor(tightness_human(), delta=0.15, cell=cell, belief_cells=belief_cells,
                                belief_halfwidth=halfwidth, pad=pad, clip=clip, margin=margin,
                                settings=reach.Settings(scheme="weno5", integrator="rk2", box_margin=max(8, band + 2),
                                                        band=band, band_edges=band_edges))
    c0 = time.process_time()
    occ = pred.predict((0.0, 0.0), (0.7, 0.3), TIGHT_TIMES)
    cpu = time.process_time() - c0
    sol = pred.last_solution
    raw = reach.Occupancy.from_values(sol.grid, TIGHT_TIMES, sol.values, margin=0.0)
    return occ, raw.sets[-1], cpu


def tightness(args):
    refs = [(0.05, 81, 0.1), (0.05, 161, 0.05)] if args.quick else [(0.05, 81, 0.1), (0.05, 161, 0.05),
                                                                    (0.025, 81, 0.1), (0.025, 161, 0.05)]
    rows = []
    prev = None
    for cell, nb, hw in refs:
        _, raw, cpu = tightness_case(cell, nb, hw, band=10)
        rows.append({"config": f"reference cell {cell} belief {nb} +-{hw}", "raw_area_T_m2": float(raw.area),
                     "occupancy_area_T_m2": float("nan"),
                     "sym_diff_to_previous_m2": float(raw.symmetric_difference(prev).area) if prev else float("nan"),
                     "cpu_s": cpu})
        prev = raw
        print(rows[-1], file=sys.stderr, flush=True)
    ref_area = float(prev.area)
    default = {"band": reach.bafrs.DEFAULT_BAND, "band_edges": reach.bafrs.DEFAULT_BAND_EDGES}
    configs = [("former default (box, no clip)", {"cell": 0.1, "belief_cells": 41, "halfwidth": 0.2, "clip": False, "band": None}),
               ("former default (band 6, clipped)", {"cell": 0.1, "belief_cells": 41, "halfwidth": 0.2, "band": 6}),
               (f"default (band {default['band']}, {default['band_edges']} edges, clipped)",
                dict(cell=0.1, belief_cells=41, halfwidth=0.2, **default)),
               ("interval +-0.1", dict(cell=0.1, belief_cells=41, halfwidth=0.1, **default)),
               ("cell 0.05", dict(cell=0.05, belief_cells=41, halfwidth=0.2, **default))]
    for name, kw in configs:
        band = kw.pop("band")
        edges = kw.pop("band_edges", "extrapolate")
        if band is None:
            pred = reach.BAFRSPredictor(tightness_human(), delta=0.15, belief_cells=kw["belief_cells"],
                                        belief_halfwidth=kw["halfwidth"], cell=kw["cell"], clip=kw["clip"],
                                        settings=reach.Settings(scheme="weno5", integrator="rk2", box_margin=8))
            c0 = time.process_time()
            occ = pred.predict((0.0, 0.0), (0.7, 0.3), TIGHT_TIMES)
            cpu = time.process_time() - c0
            sol = pred.last_solution
            raw = reach.Occupancy.from_values(sol.grid, TIGHT_TIMES, sol.values, margin=0.0).sets[-1]
        else:
            occ, raw, cpu = tightness_case(kw["cell"], kw["belief_cells"], kw["halfwidth"], band=band, pad=0.5,
                                           clip=kw.get("clip", True), band_edges=edges)
        rows.append({"config": name, "raw_area_T_m2": float(raw.area), "occupancy_area_T_m2": float(occ.sets[-1].area),
                     "sym_diff_to_previous_m2": float("nan"), "cpu_s": cpu,
                     "ratio_to_reference": float(occ.sets[-1].area) / ref_area})
        print(rows[-1], file=sys.stderr, flush=True)
    for r in rows:
        r.setdefault("ratio_to_reference", float("nan"))
    emit("BA-FRS tightness: occupancy area at T = 1.2 s vs converged raw references", rows, args.json,
         meta={"goals": "(2.5, 1), (2.5, -2)", "sigma": "pi/5", "delta": 0.15, "prior": 0.7, "horizon_s": 1.2,
               "reference_raw_area_m2": ref_area})


def main(argv=None):
    ap = parser(__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one case (prior 0.8, δ 0.2) and fewer configurations")
    ap.add_argument("--tightness", action="store_true", help="the tightness study instead (see above)")
    args = ap.parse_args(argv)
    if args.tightness:
        return tightness(args)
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
