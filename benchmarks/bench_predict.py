"""Benchmark of the BA-FRS and full-FRS predictors on the paper's setting (issue 3).

Two goals (2, 2), (2, -2), sigma pi/4, speed 0.6 m/s, prior (0.5, 0.5), delta 0.1, horizon 1.5 s,
16 output times; on the paper's grid 81 x 81 x 41 over [-4, 4]^2 x [0, 1] and on the default window
that follows the person, each with the active box (the former default, `Settings(band=None)`) and with the
narrow band (the default, `Settings(band=6)`), in the same run. Reports the median wall and CPU time per
prediction with its split (derivatives, Hamiltonian, band rebuilds, other solver work, contouring; wall times
of the last run), the solver's step count and cell updates, the final area and the peak memory of a fresh
process.

    python benchmarks/bench_predict.py [--json] [--repeats 5]
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, median_time, parser, write_docs  # noqa: E402

import reach  # noqa: E402
from reach.models import GoalDirectedHuman  # noqa: E402

TIMES = np.linspace(0.0, 1.5, 16)
PAPER_GRID = dict(lo=(-4.0, -4.0, 0.0), hi=(4.0, 4.0, 1.0), shape=(81, 81, 41))


CASES = ("bafrs-paper-grid-box", "bafrs-paper-grid-band", "bafrs-window-box", "bafrs-window-band", "frs-window")


def make(case: str):
    human = GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    band = None if case.endswith("-box") else reach.bafrs.DEFAULT_BAND
    settings = reach.Settings(scheme="weno5", integrator="rk2", mode="set", dissipation="local", box_margin=8,
                              band=band)
    if case.startswith("bafrs-paper-grid"):
        return reach.BAFRSPredictor(human, delta=0.1, grid=reach.Grid(**PAPER_GRID), settings=settings)
    if case.startswith("bafrs-window"):
        return reach.BAFRSPredictor(human, delta=0.1, settings=settings)
    if case == "frs-window":
        return reach.FullFRSPredictor(speed=0.6)
    raise ValueError(case)


def peak_memory_mb(case: str) -> float:
    """Peak resident memory (MB) of a fresh process that makes one prediction."""
    code = (f"import sys, resource; sys.path.insert(0, {os.path.dirname(__file__)!r}); import bench_predict as b; "
            f"import numpy as np; p = b.make({case!r}); p.predict((0.0, 0.0), (0.5, 0.5), b.TIMES); "
            f"print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    rows = []
    for case in CASES:
        pred = make(case)
        med, _, occ = median_time(lambda: pred.predict((0.0, 0.0), (0.5, 0.5), TIMES), args.repeats)
        cpus = []
        for _ in range(args.repeats):
            c0 = time.process_time()
            pred.predict((0.0, 0.0), (0.5, 0.5), TIMES)
            cpus.append(time.process_time() - c0)
        tm = dict(pred.last_timing)
        rows.append({
            "case": case,
            "median_s": med,
            "cpu_median_s": float(np.median(cpus)),
            "derivatives_s": tm.get("t_derivatives", float("nan")),
            "hamiltonian_s": tm.get("t_hamiltonian", float("nan")),
            "band_s": tm.get("t_band", 0.0),
            "other_s": tm.get("t_other", float("nan")),
            "contour_s": tm.get("contour", float("nan")),
            "steps": tm.get("steps", 0),
            "cells_updated_M": tm.get("cells_updated", 0) / 1e6,
            "area_T_m2": float(occ.sets[-1].area),
            "peak_MB": peak_memory_mb(case),
        })
    emit("BA-FRS prediction (paper setting)", rows, args.json,
         meta={"delta": 0.1, "horizon_s": 1.5, "output_times": 16, "cpus": os.cpu_count(),
               "load_average_1min": round(os.getloadavg()[0], 2)})
    write_docs(args, "bench_predict")


if __name__ == "__main__":
    main()
