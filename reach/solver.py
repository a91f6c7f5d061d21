"""The level-set solver: D_t V + H(z, grad V) = 0 on a uniform grid, from V(t0) = l.

Lax-Friedrichs numerical Hamiltonian (local or global dissipation), upwind derivatives
(`reach.schemes`), TVD Runge-Kutta 1/2/3, a CFL time step that lands exactly on every output time,
forward or backward, `set` or `tube` mode, and two ways of updating only the cells that matter: the
active box (the bounding box of the set, widened by a margin; the rest cannot change sign before the box
grows to them) and, with `Settings(band=w)`, the narrow band inside it (the cells within w cells of the zero
level set, `reach.narrowband`).
"""
from __future__ import annotations

import time as _time
import warnings

import numba
import numpy as np

from .cell_hamiltonian import hamiltonian_on_cells
from .errors import ReachError, ReachWarning, SettingsError
from .grid import Grid
from .narrowband import Band, band_max, band_min
from .padded_dissipation import PADDED_POOL, padded_dissipation
from .schemes import (
    GHOST,
    PARALLEL,
    SCHEMES,
    SERIAL,
    SLICED_ROWS,
    WENO5_PER_CELL,
    fill_ghosts_box,
    front_step,
)
from .settings import _STAGES, Settings
from .solution import Solution, default_margin
from .solver_outputs import OutputKeeper, SolveAgain

__all__ = ["PARALLEL_MIN_CELLS", "Settings", "Solution", "default_margin", "hamiltonian_on_cells", "solve"]

# Boxes with fewer cells than this use the serial kernels; larger ones the parallel kernels, on
# numba.get_num_threads() threads (NUMBA_NUM_THREADS=1 keeps every solve on one core). On a busy machine (a
# process pool, other jobs) each parallel region waits for a time slice of each of its threads: on our 2-core
# machine, 2 threads made a 201^2 solve 10-15x slower when the other core was busy, and gained at most 25 % on the
# 3-D benchmark when idle, so only very large boxes (4-D grids) go parallel by default.
PARALLEL_MIN_CELLS = 1_000_000

#: the active box and the band also follow the cells with V <= this many cells of V (one cell of V: the largest
#: step of the initial values across their zero level set, `reach.schemes.front_step`), not only those with
#: V <= 0: a part of the set thinner than a cell has no node with V <= 0 but nodes with V of a fraction of a cell
#: (at most half a cell for a distance-like V), and can grow back (`_Stepper.update_box`). 0 gives the box and
#: band of {V <= 0} of before (for comparisons only).
BOX_LEVEL_CELLS = 0.5
#: the margin around the cells with 0 < V <= the level is the box's margin less this many cells (at least
#: 2 GHOST): the few cells of small positive V just outside an ordinary front do not widen its box
BOX_LEVEL_MARGIN_LESS = 2


def _clock():
    """(wall, CPU) seconds now: perf_counter and the process's CPU time (all threads)."""
    return _time.perf_counter(), _time.process_time()


def _charge(stats, phase, start, end):
    """Add the wall and CPU time from `start` to `end` (`_clock` pairs) to stats t_<phase> and cpu_<phase>."""
    stats["t_" + phase] += end[0] - start[0]
    stats["cpu_" + phase] += end[1] - start[1]


def _check_inputs(system, grid, initial_values, times):
    if not isinstance(grid, Grid):
        raise ReachError(f"grid must be a reach.Grid, got {type(grid).__name__}")
    l0 = np.asarray(initial_values, dtype=float)
    if l0.shape != grid.shape:
        raise ReachError(f"initial values of shape {l0.shape} do not match the grid's shape {grid.shape}")
    if not np.all(np.isfinite(l0)):
        bad = np.argwhere(~np.isfinite(l0))[0]
        raise ReachError(f"initial values contain NaN or inf (first at index {tuple(int(i) for i in bad)})")
    times = np.asarray(times, dtype=float).reshape(-1)
    if len(times) < 1 or not np.all(np.isfinite(times)):
        raise ReachError(f"times must be a non-empty array of finite numbers, got {times}")
    if np.any(np.diff(times) <= 0):
        raise ReachError(f"times must be strictly increasing, got {times}")
    if hasattr(system, "check_grid"):
        system.check_grid(grid)
    return l0, times


class _Stepper:
    """One solve's working state: the padded value array, dissipation bounds and the active box.

    The heavy lifting is in the fused kernels of `reach.schemes`; this class only keeps the box, calls the
    system's Hamiltonian once per Runge-Kutta stage and does the bookkeeping.
    """

    #: WENO5 along the contiguous axis per cell interface (`reach.stencils._weno5_pair`); False: per cell, as
    #: before (the same numbers to rounding, slower; for the benchmark's before/after)
    weno_pairs = True
    #: the runs of cells indexed directly by the stencils (`reach.stencils._lf_row_indexed`); False: through array
    #: views of each run, as before (`SLICED_ROWS`; the same numbers, slower; for the benchmark's before/after)
    indexed_rows = True
    #: the dissipation bounds checked, and written into the padded layout, in two Numba passes
    #: (`reach.padded_dissipation`); False: the NumPy expressions of before (the same numbers)
    fused_setup = True
    #: V units: the active box and the band follow the cells with V <= this (`update_box`; set at its first call)
    box_level = None
    #: no cell has V <= 0 since the last look at the box (`update_box`; `step` warns once)
    set_vanished = False

    def __init__(self, system, grid, settings, l0):
        self.system, self.grid, self.s = system, grid, settings
        self.nd = nd = grid.ndim
        self.shape = grid.shape
        self.dx = grid.spacing
        self.inv_dx = 1.0 / np.asarray(self.dx, dtype=float)
        self.sign = 1.0 if settings.direction == "forward" else -1.0
        self.scheme = SCHEMES[settings.scheme]
        if self.scheme == SCHEMES["weno5"] and not self.weno_pairs:
            self.scheme = WENO5_PER_CELL
        if not self.indexed_rows:
            self.scheme += SLICED_ROWS
        self.pshape = tuple(n + 2 * GHOST for n in self.shape)
        self.pshape_arr = np.array(self.pshape, dtype=np.int64)
        self.V = np.zeros(self.pshape)
        self.Vf = self.V.reshape(-1)
        self.strides = np.array([s // self.V.itemsize for s in self.V.strides], dtype=np.int64)
        self.inner = tuple(slice(GHOST, GHOST + n) for n in self.shape)
        self.V[self.inner] = l0
        alpha = np.asarray(system.dissipation(grid), dtype=float)
        if alpha.ndim == 0 or alpha.shape[0] != nd:
            raise ReachError(f"{type(system).__name__}.dissipation gave {alpha.shape[:1]} axes for a {nd}-D grid")
        try:
            alpha = np.broadcast_to(alpha, (nd,) + self.shape)
        except ValueError:
            raise ReachError(f"{type(system).__name__}.dissipation gave shape {alpha.shape}, which does not "
                             f"broadcast to {(nd,) + self.shape}") from None
        setup = padded_dissipation(alpha, self.pshape, self.strides, self.inv_dx, settings.dissipation == "global",
                                   self.fused_setup, PADDED_POOL)
        if setup is None:
            raise ReachError(f"{type(system).__name__}.dissipation gave negative or non-finite bounds")
        amax, self.alpha_row, self.alpha_f, self.rate_f, self.rate_c = setup
        self.axis_speed = amax * self.inv_dx  # the largest front speed along each axis, cells per s
        self.alpha_c = np.repeat(amax[:, None], self.shape[-1], axis=1)  # one row per axis (see lf_terms)
        # an axis whose bound is zero everywhere is one the Hamiltonian does not depend on: skip its derivatives
        self.active = amax > 0
        self.box = tuple(slice(0, n) for n in self.shape)
        self.kernels = SERIAL
        self.stats = {"steps": 0, "stages": 0, "cells_updated": 0, "t_derivatives": 0.0, "t_hamiltonian": 0.0,
                      "t_other": 0.0, "cpu_derivatives": 0.0, "cpu_hamiltonian": 0.0, "cpu_other": 0.0}
        self.band = None
        if settings.band is not None:
            self.band = Band(self.shape, grid.periodic, settings.band_widths(nd))
            self.rebuild_every = settings.band_rebuild_steps()
            self.steps_since_rebuild = 0
            # "front": cells the front may have moved along each axis since the last rebuild, and the slack
            self.front_moved = None
            self.front_slack = self.band.widths - (GHOST + 1)
            self.front_slack_list = [float(w) for w in self.front_slack]
            self.stats.update(band_rebuilds=0, t_band=0.0, cpu_band=0.0)
            self.hamiltonian_cells = getattr(system, "hamiltonian_cells", None)
            self.extrapolate_axes = settings.band_extrapolated_axes(nd)
            # Settings(step_rate="band"): the step's rate and the front's speeds over the band's cells, per rebuild
            self.band_rate = None
            self.front_speed = self.axis_speed

    def release(self):
        """Give the per-cell dissipation arrays back to `PADDED_POOL` for the next solve (the solve is done)."""
        if self.rate_f is not None:
            PADDED_POOL.give(self.alpha_f, self.pshape)
            PADDED_POOL.give(self.rate_f.reshape(1, -1), self.pshape)
        self.alpha_f = self.rate_f = None

    def _box_arrays(self):
        lo = np.array([b.start for b in self.box], dtype=np.int64)
        bshape = np.array([b.stop - b.start for b in self.box], dtype=np.int64)
        return lo, bshape

    # -- the active box -----------------------------------------------------------------------------
    def update_box(self):
        """The active box: the extent of the cells with V <= 0 widened by the margin, and that of the cells with
        V <= `box_level` widened by the margin less BOX_LEVEL_MARGIN_LESS (whole periodic axes); None when no
        cell has V <= box_level, and from then on (the set stays empty: H(z, 0) = 0, so no set appears from
        nothing). `box_level` is BOX_LEVEL_CELLS cells of V across the front of the initial values: a part of
        the set thinner than a cell, which no node sees with V <= 0, keeps its nodes of small positive V in the
        box and can grow back. `set_vanished`: no cell has V <= 0 (without an active box too)."""
        if self.box is None:
            return
        lo, bshape = self._box_arrays()
        ext_lo = np.empty(self.nd, dtype=np.int64)
        ext_hi = np.empty(self.nd, dtype=np.int64)
        if not self.s.active_box:
            self.set_vanished = self.kernels.box_extent(self.Vf, self.strides, lo, bshape, 0.0, ext_lo, ext_hi) == 0
            return
        if self.box_level is None:  # the first call: V holds the initial values
            self.box_level = BOX_LEVEL_CELLS * float(front_step(self.Vf, self.strides, lo, bshape, self.active))
        found = self.kernels.box_extent(self.Vf, self.strides, lo, bshape, self.box_level, ext_lo, ext_hi)
        self.set_vanished = found < 2
        if found == 0:
            self.box = None
            return
        m = self.s.box_margin if self.band is None else max(self.s.box_margin, int(self.band.widths.max()) + 2)
        m_level = max(m - BOX_LEVEL_MARGIN_LESS, 2 * GHOST)
        start = [int(e) - m_level for e in ext_lo]
        stop = [int(e) + m_level + 1 for e in ext_hi]
        if found == 2 and self.box_level > 0.0:  # the cells with V <= 0, with the whole margin
            self.kernels.box_extent(self.Vf, self.strides, lo, bshape, 0.0, ext_lo, ext_hi)
        if found == 2:
            start = [min(a, int(e) - m) for a, e in zip(start, ext_lo)]
            stop = [max(b, int(e) + m + 1) for b, e in zip(stop, ext_hi)]
        self.box = tuple(slice(0, n) if self.grid.periodic[d] else slice(max(start[d], 0), min(stop[d], n))
                         for d, n in enumerate(self.shape))

    def band_rates(self):
        """(max over the band's cells of sum_i alpha_i / dx_i (1/s), the largest alpha_i / dx_i over them per axis
        i (cells per s)): the step's rate and the front's speeds with ``Settings(step_rate="band")``."""
        b = self.band
        speed = self.axis_speed.copy()
        if b.n_cells == 0:
            return 0.0, speed * 0.0
        for d in range(self.nd):
            if self.alpha_row[d] >= 0:
                speed[d] = band_max(self.alpha_f[self.alpha_row[d]], b.seg_base, b.seg_len) * self.inv_dx[d]
        rate = self.rate_c if self.rate_c is not None else float(band_max(self.rate_f, b.seg_base, b.seg_len))
        return rate, speed

    def step_length(self, rate, t, t_stop):
        """The step from t for a rate (1/s): cfl / rate, landing exactly on t_stop."""
        dt = t_stop - t if rate <= 0 else min(self.s.cfl / rate, t_stop - t)
        if t + dt > t_stop - 1e-12 * max(1.0, abs(t_stop)):
            dt = t_stop - t
        return dt

    def max_rate(self):
        """max over the box of sum_i alpha_i / dx_i (1/s): the CFL step is cfl / this."""
        if self.rate_c is not None:
            return self.rate_c
        lo, bshape = self._box_arrays()
        return float(self.kernels.box_max(self.rate_f, self.strides, lo, bshape))

    # -- one Runge-Kutta stage: V <- a u0 + (1 - a) (V + dt L(V)) on the box ---------------------------
    def stage(self, t, dt, a, u0, lo, bshape, p, diss, last):
        t0 = _clock()
        box = self.box
        k = self.kernels
        if self.band is not None and self.extrapolate_axes.any():
            self.band.extrapolate(self.Vf, self.strides, self.extrapolate_axes)
        for d in range(self.nd):
            if self.active[d] and (box[d].start < GHOST or box[d].stop > self.shape[d] - GHOST):
                fill_ghosts_box(self.Vf, self.strides, self.pshape_arr, lo, bshape, d, self.grid.periodic[d])
        if self.band is not None:
            return self.band_stage(t, dt, a, u0, p, diss, last, t0)
        k.lf_terms(self.Vf, self.strides, lo, bshape, self.inv_dx, self.scheme, self.sign, self.active,
                   self.alpha_c, self.alpha_row, self.alpha_f, p, diss)
        t1 = _clock()
        bsh = tuple(int(n) for n in bshape)
        h = self.system.hamiltonian(self.grid, box, t, p.reshape((self.nd,) + bsh))
        h = np.asarray(h, dtype=float)
        if h.shape != bsh or not h.flags.c_contiguous or not h.flags.writeable:
            try:
                h = np.array(np.broadcast_to(h, bsh), order="C")  # a fresh writeable array: no new kernel type
            except ValueError:
                raise ReachError(f"{type(self.system).__name__}.hamiltonian returned shape {h.shape} for a box "
                                 f"of shape {bsh}") from None
        t2 = _clock()
        k.rk_update(self.Vf, self.strides, lo, bshape, u0, h.reshape(-1), diss, dt, a,
                    last and self.s.mode == "tube")
        st = self.stats
        _charge(st, "derivatives", t0, t1)
        _charge(st, "hamiltonian", t1, t2)
        _charge(st, "other", t2, _clock())
        st["stages"] += 1
        st["cells_updated"] += int(u0.shape[0])

    def band_stage(self, t, dt, a, u0, p, diss, last, t0):
        """`stage` on the narrow band: the same kernels' bodies on the band's segments."""
        b = self.band
        lf, rk, _ = b.kernels(self.kernels.parallel)
        lf(self.Vf, self.strides, b.seg_base, b.seg_len, b.seg_off, self.inv_dx, self.scheme, self.sign,
           self.active, self.alpha_c, self.alpha_row, self.alpha_f, p, diss)
        t1 = _clock()
        n = b.n_cells
        if self.hamiltonian_cells is not None:
            h = self.hamiltonian_cells(self.grid, b.cells, t, p)
        else:
            h = hamiltonian_on_cells(self.system, self.grid, b.cells, t, p)
        h = np.asarray(h, dtype=float)
        if h.shape != (n,) or not h.flags.c_contiguous:
            try:
                h = np.array(np.broadcast_to(h, (n,)), order="C")
            except ValueError:
                raise ReachError(f"{type(self.system).__name__}.hamiltonian_cells returned shape {h.shape} for "
                                 f"{n} cells") from None
        t2 = _clock()
        rk(self.Vf, b.seg_base, b.seg_len, b.seg_off, u0, h, diss, dt, a, last and self.s.mode == "tube")
        st = self.stats
        _charge(st, "derivatives", t0, t1)
        _charge(st, "hamiltonian", t1, t2)
        _charge(st, "other", t2, _clock())
        st["stages"] += 1
        st["cells_updated"] += n

    def rebuild_due(self, dt):
        """Whether the band must be rebuilt before a step of dt seconds (`Settings.band_rebuild`)."""
        if self.s.band_rebuild != "front":
            return self.steps_since_rebuild % self.rebuild_every == 0
        travel = [dt * float(v) for v in self.front_speed]  # cells along each axis, at most, in this step
        moved = self.front_moved
        if moved is None or any(m + v > w for m, v, w in zip(moved, travel, self.front_slack_list)):
            self.front_moved = travel
            return True
        self.front_moved = [m + v for m, v in zip(moved, travel)]
        return False

    def step(self, t, t_stop):
        """One TVD Runge-Kutta step from t, no further than t_stop; returns the new time."""
        had_set = self.box is not None
        on_band = self.band is not None and self.s.step_rate == "band"
        due = None
        if on_band and self.band_rate is not None and had_set:
            # the step from the band's rate; the box only matters at a rebuild (the front stays inside the band
            # until then): between rebuilds only whether the band still holds a cell with V <= 0
            dt = self.step_length(self.band_rate, t, t_stop)
            due = self.rebuild_due(dt)
            if due:
                self.update_box()
            else:
                least = band_min(self.Vf, self.band.seg_base, self.band.seg_len)
                self.set_vanished = least > 0.0
                if least > self.box_level:
                    self.box = None
        else:
            self.update_box()
        if (self.box is None or self.set_vanished) and "empty_from" not in self.stats:  # the first time only
            if not np.isfinite(self.V[self.inner]).all():
                raise ReachError(f"the solution became NaN or infinite by t = {t:g}: check "
                                 f"{type(self.system).__name__}.hamiltonian and .dissipation")
            self.stats["empty_from"] = float(t)
            if self.stats["steps"] > 0:
                warnings.warn(
                    f"the set {{V <= 0}} vanished at t = {t:g}: a set only a cell or two wide can be erased by the "
                    f"Lax-Friedrichs dissipation in mode 'set'; use mode='tube', a finer grid or a larger "
                    f"initial set", ReachWarning, stacklevel=3)
        if self.box is None:  # nothing within box_level of the set: nothing can be reached
            return t_stop
        if due is None:
            dt = self.step_length(self.max_rate(), t, t_stop)
        lo, bshape = self._box_arrays()
        n = int(np.prod(bshape))
        self.kernels = PARALLEL if n >= PARALLEL_MIN_CELLS and numba.get_num_threads() > 1 else SERIAL
        if self.band is not None:
            tb = _clock()
            if due is None:
                due = self.rebuild_due(dt)
            if due:
                self.band.rebuild(self.Vf, self.strides, lo, bshape, self.box_level)
                self.stats["band_rebuilds"] += 1
                if on_band:  # the new band's cells set the step and the front's speeds until the next rebuild
                    self.band_rate, self.front_speed = self.band_rates()
                    dt = self.step_length(self.band_rate, t, t_stop)
                    self.front_moved = [dt * float(v) for v in self.front_speed]
            self.steps_since_rebuild += 1
            n = self.band.n_cells
            self.kernels = PARALLEL if n >= PARALLEL_MIN_CELLS and numba.get_num_threads() > 1 else SERIAL
            u0 = np.empty(n)
            b = self.band
            b.kernels(self.kernels.parallel)[2](self.Vf, b.seg_base, b.seg_len, b.seg_off, u0)
            _charge(self.stats, "band", tb, _clock())
        else:
            u0 = np.empty(n)
            self.kernels.box_gather(self.Vf, self.strides, lo, bshape, u0)
        p = np.empty((self.nd, n))
        diss = np.empty(n)
        stages = _STAGES[self.s.integrator]
        for i, (a, c) in enumerate(stages):
            self.stage(t + c * dt, dt, a, u0, lo, bshape, p, diss, i == len(stages) - 1)
        self.stats["steps"] += 1
        return t + dt


def solve(system, grid: Grid, initial_values, times, settings: Settings | None = None, *, outputs: str = "full",
          project_onto=(0, 1)) -> Solution:
    """Solve D_t V + H(z, grad V) = 0 from V(times[0]) = initial_values and return V at every output time.

    Parameters
    ----------
    system : System
        The dynamics: a `reach.System` (its `hamiltonian` and `dissipation` on `grid`).
    grid : Grid
        The grid the values live on.
    initial_values : array_like, shape grid.shape
        V at times[0], finite; the initial (forward) or target (backward) set is {V <= 0}, e.g. a signed
        distance from `Grid.ball` or `Grid.box`.
    times : array_like, shape (T,)
        Output times, s, strictly increasing, T >= 1; for backward problems, time elapsed backward from the
        target. The time step lands exactly on every one of them.
    settings : Settings, optional
        Numerical settings; default ``Settings()`` (WENO5, RK3, CFL 0.75, set mode, forward, active box).
    outputs : {"full", "projection"}
        What the solution keeps of each output time: "full", the values on the whole grid; "projection", only
        their minimum over the axes other than `project_onto` (what an occupancy on those axes reads; a 2-D
        array per time instead of a grid-sized one). The solve is the same either way; a projection-only
        solution computes its full `Solution.values` on first use by solving again (`Solution.outputs`).
    project_onto : tuple of int
        The two grid axes of the projection (default x and y, (0, 1)); only with ``outputs="projection"``.

    Returns
    -------
    Solution
        The values, of shape (T, *grid.shape), with ``values[0] = initial_values``, or with
        ``outputs="projection"`` their projection `Solution.projection`, and solver statistics.

    Raises
    ------
    ReachError
        When the grid, initial values or times are malformed, the system's dissipation bounds do not fit the
        grid or are negative, or the solution becomes NaN or infinite.
    SettingsError
        When `settings` is not a `reach.Settings`, `outputs` is neither "full" nor "projection", or
        with ``outputs="projection"`` `project_onto` are not two distinct axes of the grid.

    Warns
    -----
    ReachWarning
        When the set {V <= 0} vanishes after the first step (a set a cell or two wide erased by the
        dissipation in set mode).
    """
    settings = settings or Settings()
    if not isinstance(settings, Settings):
        raise SettingsError(f"settings must be a reach.Settings, got {type(settings).__name__}")
    l0, times = _check_inputs(system, grid, initial_values, times)
    keep = OutputKeeper(grid, len(times), outputs, project_onto)  # checks `outputs` and `project_onto`
    wall = _time.perf_counter()
    st = _Stepper(system, grid, settings, l0)
    keep.keep(0, st.Vf, st.strides)
    t = times[0]
    for k in range(1, len(times)):
        while t < times[k]:
            t = st.step(t, times[k])
        t = times[k]
        if not keep.keep(k, st.Vf, st.strides):  # the values at times[k], or their projection, checked finite
            raise ReachError(f"the solution became NaN or infinite by t = {t:g}: check "
                             f"{type(system).__name__}.hamiltonian and .dissipation")
    st.release()
    st.stats["wall"] = _time.perf_counter() - wall
    if keep.values is not None:
        return Solution(grid=grid, times=times, values=keep.values, settings=settings, stats=st.stats)
    # what solving again starts from: a copy, whatever the caller does with its array afterwards
    return Solution(grid=grid, times=times, settings=settings, stats=st.stats, projection=keep.projection,
                    project_onto=keep.dims, recompute=SolveAgain(system, grid, l0.copy(), times, settings))

