"""The CPU cost and the area of reach.BAFRSPredictor's default belief grid against the former default, in one run.

The default for two hypotheses is 61 belief cells with `belief_estimate="least"` (the smaller of the worst-model
bound and the estimate from a second solve at half the belief resolution) and a belief band of 15 cells; the
former default was 41 cells with the bound and a belief band of 10 cells (`reach.bafrs_defaults`). Two cases:

- the tightness case (goals (2.5, 1) and (2.5, -2), sigma pi/5, 0.6 m/s, δ 0.15, prior (0.7, 0.3), 1.2 s, the
  automatic window of 0.1 m; docs/guide/bafrs_numerics.md, "How tight the result is"), whose converged raw set
  has 0.977 m^2 at T;
- the paper's setting (goals (2, +-2), sigma pi/4, 0.6 m/s, δ 0.1, prior (0.5, 0.5), 1.5 s) on the fixed grid
  81 x 81 over [-4, 4]^2 times 41 (former) or 61 (default) belief points.

The timed runs go round the configurations (one run of each in turn, `--repeats` rounds, after one untimed run
of each); reported: the median CPU seconds per prediction (`time.process_time`), the ratio to the former
default, the belief allowance and the area at the last time. Run it with NUMBA_NUM_THREADS=1 for one core.

    python benchmarks/bench_bafrs_defaults.py [--json] [--repeats 5] [--write-docs]
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs

import reach

#: the converged raw area of the tightness case at T, m^2 (benchmarks/study_bafrs_resolution.py --tightness)
TIGHTNESS_REFERENCE_M2 = 0.977
FORMER = {"belief_cells": 41, "belief_estimate": "bound"}


def cases():
    """(case, configuration, make() -> predictor, belief, times) of every timed configuration."""
    tight = reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6, sigma=np.pi / 5)
    paper = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    tight_times, paper_times = np.linspace(0.0, 1.2, 13), np.linspace(0.0, 1.5, 16)

    def paper_grid(n):
        return reach.Grid((-4.0, -4.0, 0.0), (4.0, 4.0, 1.0), (81, 81, n))

    return [
        ("tightness", "former default (41 cells, bound)",
         lambda: reach.BAFRSPredictor(tight, delta=0.15, **FORMER), (0.7, 0.3), tight_times),
        ("tightness", "default (61 cells, least)",
         lambda: reach.BAFRSPredictor(tight, delta=0.15), (0.7, 0.3), tight_times),
        ("paper grid", "former default (81 x 81 x 41, bound)",
         lambda: reach.BAFRSPredictor(paper, delta=0.1, grid=paper_grid(41), belief_estimate="bound"), (0.5, 0.5),
         paper_times),
        ("paper grid", "default (81 x 81 x 61, least)",
         lambda: reach.BAFRSPredictor(paper, delta=0.1, grid=paper_grid(61)), (0.5, 0.5), paper_times),
    ]


def main(argv=None):
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    runs = []
    for case, label, make, belief, times in cases():
        pred = make()
        pred.predict((0.0, 0.0), belief, times)          # compiles, untimed
        runs.append((case, label, pred, belief, times, []))
    for _ in range(args.repeats):
        for case, label, pred, belief, times, cpus in runs:
            c0 = time.process_time()
            occ = pred.predict((0.0, 0.0), belief, times)
            cpus.append(time.process_time() - c0)
    rows, former_cpu = [], {}
    for case, label, pred, belief, times, cpus in runs:
        occ = pred.predict((0.0, 0.0), belief, times)
        cpu = float(np.median(cpus))
        former_cpu.setdefault(case, cpu)
        area = float(occ.sets[-1].area)
        rows.append({"case": case, "configuration": label, "belief_cells": pred.last_solution.grid.shape[2],
                     "belief_estimate": pred.belief_estimate, "belief_band": pred.settings.band[2],
                     "cpu_median_s": cpu, "cpu_ratio_to_former": cpu / former_cpu[case],
                     "belief_allowance_T_m": float(pred.last_belief_margins[-1]), "area_T_m2": area,
                     "area_ratio_to_converged": area / TIGHTNESS_REFERENCE_M2 if case == "tightness" else float("nan")})
        print(rows[-1], file=sys.stderr, flush=True)
    emit("BA-FRS default belief grid: CPU seconds per prediction and area, the default vs the former", rows,
         args.json, meta={"repeats": args.repeats, "numba_threads": os.environ.get("NUMBA_NUM_THREADS", "all"),
                          "tightness_converged_area_m2": TIGHTNESS_REFERENCE_M2})
    write_docs(args, "bench_bafrs_defaults")


if __name__ == "__main__":
    main()
