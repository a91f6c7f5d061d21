"""Benchmark of the BA-FRS and full-FRS predictors on the paper's setting (issues 3 and 11).

Two goals (2, 2), (2, -2), sigma pi/4, speed 0.6 m/s, prior (0.5, 0.5), delta 0.1, horizon 1.5 s,
16 output times; on the paper's grid 81 x 81 x 41 over [-4, 4]^2 x [0, 1] and on the default window
that follows the person, every BA-FRS case with 41 belief cells and the worst-model belief allowance (the
predictor's default for two hypotheses is now 61 cells with the halved estimate: benchmarks/bench_bafrs_defaults.py
measures it against this one). In the same run, on one Numba thread:

- `box`: the active box with margin 8 (the default before the narrow band, `Settings(band=None)`);
- `band6-kernel-before`: the narrow band of 6 cells with extrapolated edges (the default before issue 11) and
  the Hamiltonian kernel of before issue 11 (`_bafrs_kernel_before.py`);
- `band6`: the same band with the current kernel;
- `uniform10`: the uniform band of 10 cells with frozen edges on every axis (`reach.bafrs.UNIFORM_BAND`, the
  predictor's default before the per-axis band);
- `default-no-tables`: the predictor's default settings (the per-axis band of `reach.bafrs.default_band_settings`)
  without the per-cell heading tables (`BAFRSSystem.tabulate = False`);
- `default-tables-before`: the predictor's default settings with the heading tables as they were before
  (`MixtureTables.fused = False`, `MixtureTables.incremental = False`: separate loops over the headings, every
  row recomputed at a rebuild);
- `default-step-before`: the predictor's default settings with the time stepping and the WENO5 kernel of before
  (`step_rate="box"`: the CFL rate over the active box and the box recomputed at every step;
  `reach.solver._Stepper.weno_pairs = False`: WENO5 evaluated per cell along every axis);
- `default-setup-before`: the predictor's default settings with the set-up and read-out of before: the
  dissipation bounds checked and padded by NumPy (`reach.solver._Stepper.fused_setup = False`), the heading
  tables' kept rows found by searchsorted into fresh arrays at every rebuild (`MixtureTables.merge = False`,
  `MixtureTables.reuse_buffers = False`), the occupancy's minimum over the belief axis by NumPy and the contours
  through `contourpy.contour_generator` (`reach.contours.DIRECT_GENERATOR = False`), and the full values of
  every output time kept (as `-outputs-before`);
- `default-step4-before`: the predictor's default settings with the solver step's kernels of before: the
  stencils' runs of cells taken as array views (`reach.solver._Stepper.indexed_rows = False`; now indexed
  directly) and the one-pass heading tables of every heading with a mask (`MixtureTables.runs = False`; now only
  the allowed headings' ratios, as runs, `reach.bafrs_tables.RunTables`); the same numbers bit for bit;
- `default-outputs-before`: the predictor's default settings, its solve keeping the full values of every output
  time (`reach.solve(..., outputs="full")`, 16 grid-sized arrays) and the occupancy and the edge check reading
  them, instead of only their minimum over the belief axis (`outputs="projection"`, what `predict` asks for);
- `default-level-before`: the predictor's default settings with the active box and the band of {V <= 0} alone
  (`reach.solver.BOX_LEVEL_CELLS = 0`; the default also follows the cells with V within half a cell of V);
- `default`: the predictor's default settings: a band of 7 cells along x and y with extrapolated edges and of
  10 cells along the belief axis with frozen edges, rebuilt when the front may have moved, the CFL rate and the
  front's speeds taken over the band's cells (`step_rate="band"`), WENO5 per cell interface along the contiguous
  (belief) axis, and only the (x, y) projection of each output time kept.

The timed runs go round the cases (one run of each case in turn, `--repeats` rounds). Reports the median
wall and CPU time per prediction, the median CPU time split per phase (derivatives and
band-edge ghost cells, Hamiltonian, band rebuilds, other solver work, contouring, and the rest: set-up, the
active box, the step's rate, the outputs kept), the solver's step count and
cell updates, the final area, the largest distance of the raw zero level sets to the full grid's (in cells;
one full-grid solve per grid) and the peak memory of a fresh process.

    python benchmarks/bench_predict.py [--json] [--repeats 5] [--write-docs]
"""
from __future__ import annotations

import contextlib
import dataclasses
import os
import subprocess
import sys
import time

import numba
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _bafrs_kernel_before import use_kernel_before
from _common import emit, parser, write_docs

import reach
import reach.contours
import reach.occupancy_from_grid
import reach.solver
from reach.goal_directed_human import GoalDirectedHuman

TIMES = np.linspace(0.0, 1.5, 16)
# the CPU time per phase (`Solution.stats`, `BAFRSPredictor.last_timing`), each the median over the timed runs
PHASES = ("cpu_derivatives", "cpu_hamiltonian", "cpu_band", "cpu_other", "cpu_contour")
PAPER_GRID = {"lo": (-4.0, -4.0, 0.0), "hi": (4.0, 4.0, 1.0), "shape": (81, 81, 41)}

CASES = ("bafrs-paper-grid-box", "bafrs-paper-grid-band6-kernel-before", "bafrs-paper-grid-band6",
         "bafrs-paper-grid-default-no-tables", "bafrs-paper-grid-default-tables-before",
         "bafrs-paper-grid-default-step-before", "bafrs-paper-grid-default-step4-before",
         "bafrs-paper-grid-default-setup-before", "bafrs-paper-grid-default-outputs-before",
         "bafrs-paper-grid-default-level-before", "bafrs-paper-grid-default", "bafrs-paper-grid-uniform10",
         "bafrs-window-box", "bafrs-window-band6", "bafrs-window-default-tables-before", "bafrs-window-default-step-before",
         "bafrs-window-default-outputs-before", "bafrs-window-default-level-before", "bafrs-window-default", "bafrs-window-uniform10", "frs-window")


#: the belief grid and allowance every case keeps (the paper's 41 belief points and the worst-model bound): the
#: predictor's default for two hypotheses is now 61 cells with `belief_estimate="least"`, measured against this one
#: by benchmarks/bench_bafrs_defaults.py
ISSUE_BELIEF = {"belief_cells": 41, "belief_estimate": "bound"}


def settings_for(case: str):
    """The solver settings of a BA-FRS case (None: the predictor's default)."""
    old = reach.Settings(scheme="weno5", integrator="rk2", mode="set", dissipation="local", box_margin=8)
    if case.endswith("-box"):
        return old
    if "-band6" in case:
        return dataclasses.replace(old, band=6)
    if case.endswith("-uniform10"):
        base = make(case.replace("-uniform10", "-default")).settings
        return dataclasses.replace(base, band=reach.bafrs.UNIFORM_BAND, band_edges=reach.bafrs.UNIFORM_BAND_EDGES,
                                   band_rebuild=None)
    if case.endswith("-step-before"):
        return dataclasses.replace(make(case.replace("-step-before", "")).settings, step_rate="box")
    return None


class FullOutputPredictor(reach.BAFRSPredictor):
    """The BA-FRS predictor with the read-out of before: its solve keeps the full values of every output time
    whatever `predict` asks for, and the occupancy and the edge check read them."""

    def solve(self, position, belief, times, outputs="full"):
        return super().solve(position, belief, times, outputs="full")


def make(case: str, settings=None):
    """The predictor of a case; `settings` overrides the case's solver settings."""
    human = GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    settings = settings or settings_for(case)
    cls = FullOutputPredictor if case.endswith(("-outputs-before", "-setup-before")) else reach.BAFRSPredictor
    if case.startswith("bafrs-paper-grid"):
        return cls(human, delta=0.1, grid=reach.Grid(**PAPER_GRID), settings=settings, **ISSUE_BELIEF)
    if case.startswith("bafrs-window"):
        return cls(human, delta=0.1, settings=settings, **ISSUE_BELIEF)
    if case == "frs-window":
        return reach.FullFRSPredictor(speed=0.6)
    raise ValueError(case)


def make_for_timing(case: str):
    """The predictor of a case, its system set up as the case says: the kernel of before and the default
    without tables recompute the heading data at every stage."""
    pred = make(case)
    if not case.startswith("bafrs"):
        return pred
    system = pred.system_for(pred.grid_for((0.0, 0.0), TIMES[-1] - TIMES[0]))
    if case.endswith(("-kernel-before", "-no-tables")):
        system.tabulate = False
    if case.endswith("-tables-before"):
        system._tables.fused = system._tables.incremental = False
    if case.endswith("-setup-before"):
        system._tables.merge = system._tables.reuse_buffers = False
    if case.endswith("-step4-before"):
        system._tables.runs = False
    return pred


@contextlib.contextmanager
def weno_per_cell():
    """WENO5 evaluated per cell along every axis (the solver's kernel before the per-interface evaluation)."""
    old = reach.solver._Stepper.weno_pairs
    reach.solver._Stepper.weno_pairs = False
    try:
        yield
    finally:
        reach.solver._Stepper.weno_pairs = old


@contextlib.contextmanager
def setup_before():
    """The solver's dissipation set-up by NumPy, the occupancy's minimum over the belief axis by NumPy and the
    contours through `contourpy.contour_generator` (the code before `reach.padded_dissipation`, `min_over_axes`
    and `reach.contours.DIRECT_GENERATOR`)."""
    ofg = reach.occupancy_from_grid
    old = reach.solver._Stepper.fused_setup, ofg.min_over_axes, reach.contours.DIRECT_GENERATOR
    reach.solver._Stepper.fused_setup = reach.contours.DIRECT_GENERATOR = False
    ofg.min_over_axes = lambda values, axes: values.min(axis=axes)
    try:
        yield
    finally:
        reach.solver._Stepper.fused_setup, ofg.min_over_axes, reach.contours.DIRECT_GENERATOR = old


@contextlib.contextmanager
def box_level_before():
    """The active box and the band of {V <= 0} alone (`reach.solver.BOX_LEVEL_CELLS = 0`)."""
    old = reach.solver.BOX_LEVEL_CELLS
    reach.solver.BOX_LEVEL_CELLS = 0.0
    try:
        yield
    finally:
        reach.solver.BOX_LEVEL_CELLS = old


@contextlib.contextmanager
def sliced_rows():
    """The stencils' runs of cells taken as array views (`reach.stencils._lf_row_sliced`, the body before
    `_lf_row_indexed`)."""
    old = reach.solver._Stepper.indexed_rows
    reach.solver._Stepper.indexed_rows = False
    try:
        yield
    finally:
        reach.solver._Stepper.indexed_rows = old


def kernel_context(case: str):
    """The kernels a case runs with: the Hamiltonian of before issue 11 for `-kernel-before`, WENO5 per cell for
    `-step-before`, the stencils' rows as views for `-step4-before`, the NumPy set-up and read-out for
    `-setup-before`, the current ones otherwise."""
    if case.endswith("-kernel-before"):
        return use_kernel_before()
    if case.endswith("-step-before"):
        return weno_per_cell()
    if case.endswith("-step4-before"):
        return sliced_rows()
    if case.endswith("-setup-before"):
        return setup_before()
    if case.endswith("-level-before"):
        return box_level_before()
    return contextlib.nullcontext()


def full_grid_values(case: str) -> np.ndarray:
    """The full-grid solve (no active box, no band) of a BA-FRS case's grid: the reference of the distances."""
    pred = make(case)
    pred.settings = dataclasses.replace(pred.settings, band=None, active_box=False)
    return pred.solve((0.0, 0.0), (0.5, 0.5), TIMES).values


def front_distance_cells(grid, a, b) -> float:
    """Largest Hausdorff distance (cells) between the raw zero level sets of two solutions over the times."""
    A = reach.Occupancy.from_values(grid, TIMES, a, dims=(0, 1), margin=0.0)
    B = reach.Occupancy.from_values(grid, TIMES, b, dims=(0, 1), margin=0.0)
    return max(A.sets[k].hausdorff_distance(B.sets[k]) for k in range(1, len(TIMES))) / grid.spacing[0]


def peak_memory_mb(case: str) -> float:
    """Peak resident memory (MB) of a fresh process that makes one prediction.

    Read from the process's VmHWM (Linux): `ru_maxrss` keeps the peak of the process image before `exec`, i.e.
    of this benchmark's own process at the fork, whenever that is the larger."""
    code = (f"import sys, resource; sys.path.insert(0, {os.path.dirname(__file__)!r}); import bench_predict as b; "
            f"import numpy as np; p = b.make({case!r}); p.predict((0.0, 0.0), (0.5, 0.5), b.TIMES); "
            f"hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')] "
            f"if sys.platform.startswith('linux') else []; "
            f"print(int(hwm[0].split()[1]) / 1024 if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    return float(out.stdout.strip().splitlines()[-1])


def timed_predict(pred, case):
    """One prediction of a case: (wall s, CPU s, occupancy, the predictor's `last_timing`)."""
    with kernel_context(case):
        w0, c0 = time.perf_counter(), time.process_time()
        occ = pred.predict((0.0, 0.0), (0.5, 0.5), TIMES)
        return time.perf_counter() - w0, time.process_time() - c0, occ, dict(pred.last_timing)


def main(argv=None):
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    numba.set_num_threads(1)
    preds = {}
    for case in CASES:  # set up and warm up every case
        pred = make_for_timing(case)
        try:
            timed_predict(pred, case)
        except TypeError as err:  # the kernel of before no longer takes the arguments BAFRSSystem passes
            if not case.endswith("-kernel-before"):
                raise
            print(f"{case}: skipped, the kernel of before does not match reach.bafrs any more ({err})",
                  file=sys.stderr)
            continue
        preds[case] = pred
    # the timed runs go round the cases, so that a change of the machine's load falls on every case alike
    runs = {case: [] for case in preds}
    for _ in range(args.repeats):
        for case, pred in preds.items():
            runs[case].append(timed_predict(pred, case))
    references = {}
    rows = []
    for case, pred in preds.items():
        walls, cpus, occs, timings = zip(*runs[case])
        tm, occ = timings[-1], occs[-1]
        distance = float("nan")
        if case.startswith("bafrs"):
            key = case.split("-")[1]
            if key not in references:  # the full grid (no active box, no band)
                references[key] = full_grid_values(case)
            distance = front_distance_cells(pred.last_solution.grid, references[key], pred.last_solution.projection())
        rows.append({
            "case": case,
            "median_s": float(np.median(walls)),
            "cpu_median_s": float(np.median(cpus)),
            **{k + "_s": float(np.median([t.get(k, 0.0 if k == "cpu_band" else float("nan")) for t in timings]))
               for k in PHASES},
            "cpu_rest_s": float(np.median([c - sum(t.get(k, 0.0) for k in PHASES) for c, t in zip(cpus, timings)])),
            "steps": tm.get("steps", 0),
            "cells_updated_M": tm.get("cells_updated", 0) / 1e6,
            "ns_per_cell_update": 1e9 * float(np.median(cpus)) / max(tm.get("cells_updated", 0), 1),
            "area_T_m2": float(occ.sets[-1].area),
            "to_full_grid_cells": distance,
            "peak_MB": peak_memory_mb(case),
        })
    emit("BA-FRS prediction (paper setting)", rows, args.json,
         meta={"delta": 0.1, "horizon_s": 1.5, "output_times": 16, "numba_threads": 1,
               "default_band": str(reach.bafrs.default_band_settings(1)["band"]),
               "default_band_edges": str(reach.bafrs.default_band_settings(1)["band_edges"]),
               "cpus": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2)})
    write_docs(args, "bench_predict")


if __name__ == "__main__":
    main()
