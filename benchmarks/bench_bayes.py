"""Benchmark of the Bayesian grid predictor and the human-model tools (issue 3).

The paper's setting: two goals (2, 2), (2, -2), sigma pi/4, speed 0.6 m/s, prior (0.5, 0.5), horizon 1.5 s,
16 output times, heading redrawn every 0.1 s, initial disk 0.1 m, window following the person. Reports the
median (and minimum) time per prediction with the median split (likelihood table, propagation,
contouring), the share of 20 000 Monte-Carlo end points inside the 95 % set, and the set's area; then the
allowed-heading mask on the BA-FRS paper grid (81 x 81 cells x 41 beliefs, 64 headings) and the δ-likely path sampler (1000 paths).
Target: a Bayesian prediction in under 0.2 s.

    python benchmarks/bench_bayes.py [--json] [--repeats 7]
"""
from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, median_time, parser, write_docs  # noqa: E402

import reach  # noqa: E402

TIMES = np.linspace(0.0, 1.5, 16)
HUMAN = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
PRIOR = (0.5, 0.5)


def bayes_rows(repeats: int) -> list:
    rng = np.random.default_rng(0)
    ends = reach.sample_trajectories(HUMAN, (0.0, 0.0), PRIOR, TIMES, 20000, rng, initial_radius=0.1)[:, -1]
    rows = []
    for cell in (0.05, 0.025, 0.02):
        pred = reach.BayesPredictor(HUMAN, mass=0.95, cell=cell)
        splits = []

        def run():
            occupancy = pred.predict((0.0, 0.0), PRIOR, TIMES)
            splits.append(dict(pred.last_timing))
            return occupancy

        med, times, occ = median_time(run, repeats)
        splits = splits[1:]  # drop the warm-up
        grid, _, _ = pred.distribution((0.0, 0.0), PRIOR, TIMES)
        rows.append({
            "case": f"bayes cell {cell} m",
            "grid": "x".join(map(str, grid.shape)),
            "median_s": med,
            "min_s": min(times),
            "likelihood_s": float(np.median([s["t_likelihood"] for s in splits])),
            "propagate_s": float(np.median([s["t_propagate"] for s in splits])),
            "contour_s": float(np.median([s["t_contour"] for s in splits])),
            "mc_share_in_95pct_set": float(occ.contains(ends, TIMES[-1]).mean()),
            "area_T_m2": float(occ.areas()[-1]),
        })
    return rows


def tool_rows(repeats: int) -> list:
    xs = np.linspace(-4, 4, 81)
    gx, gy = np.meshgrid(xs, xs, indexing="ij")
    p = np.linspace(0, 1, 41)
    positions = np.repeat(np.stack([gx.ravel(), gy.ravel()], 1), len(p), axis=0)
    beliefs = np.tile(np.stack([p, 1 - p], 1), (len(xs) ** 2, 1))
    med_mask, _, mask = median_time(lambda: reach.allowed_mask(HUMAN, beliefs, positions, 0.1, n_headings=64),
                                    max(1, repeats // 2))
    rng = np.random.default_rng(1)
    med_mc, _, _ = median_time(lambda: reach.sample_delta_likely_paths(HUMAN, (0.0, 0.0), (0.9, 0.1), TIMES, 0.2,
                                                                       n=1000, rng=rng), max(1, repeats // 2))
    return [
        {"case": "allowed_mask 81x81x41 cells, 64 headings, δ 0.1", "median_s": med_mask,
         "allowed_share": float(mask.mean())},
        {"case": "sample_delta_likely_paths 1000 paths, 1.5 s, prior 0.9, δ 0.2", "median_s": med_mc},
    ]


def main(argv=None):
    p = parser(__doc__.splitlines()[0])
    p.set_defaults(repeats=7)
    args = p.parse_args(argv)
    meta = {"horizon_s": 1.5, "n_times": 16, "prior": PRIOR, "speed": 0.6, "sigma": "pi/4", "cpus": os.cpu_count()}
    rows = bayes_rows(args.repeats)
    tools = tool_rows(args.repeats)
    if args.json:
        emit("bench_bayes", rows + tools, True, meta)
    else:
        emit("Bayesian predictor (target < 0.2 s)", rows, False, meta)
        print()
        emit("human-model tools", tools, False)
    write_docs(args, "bench_bayes")


if __name__ == "__main__":
    main()
