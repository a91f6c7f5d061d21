"""The level-set solver: D_t V + H(z, grad V) = 0 on a uniform grid, from V(t0) = l.

Lax-Friedrichs numerical Hamiltonian (local or global dissipation), upwind derivatives
(`reach.schemes`), TVD Runge-Kutta 1/2/3, a CFL time step that lands exactly on every output time,
forward or backward, `set` or `tube` mode, and an active box: only the cells near the set are
updated (the rest cannot change sign before the box grows to them).
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np

from .errors import ReachError, SettingsError
from .grid import Grid
from .occupancy import Occupancy
from .schemes import GHOST, ORDER, SCHEMES, fill_ghosts

_INTEGRATORS = {"rk1": 1, "rk2": 2, "rk3": 3, "euler": 1}


@dataclass(frozen=True)
class Settings:
    """Numerical settings of `solve` (immutable).

    scheme: "first", "eno2" or "weno5"; integrator: "rk1", "rk2" or "rk3" (TVD Runge-Kutta);
    cfl in (0, 1]; mode: "set" (the set at exactly t) or "tube" (reached by time t: V only decreases);
    direction: "forward" (reachable from the initial set) or "backward" (can reach it);
    dissipation: "local" (per-cell bounds from the system) or "global" (their maximum over the grid);
    active_box: update only a box around {V <= 0} widened by `box_margin` cells (exact for sets whose
    front moves at most one cell per step, which the CFL condition guarantees).
    """

    scheme: str = "weno5"
    integrator: str = "rk3"
    cfl: float = 0.75
    mode: str = "set"
    direction: str = "forward"
    dissipation: str = "local"
    active_box: bool = True
    box_margin: int = 12

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise SettingsError(f"unknown scheme {self.scheme!r}; choose one of {sorted(SCHEMES)}")
        if self.integrator not in _INTEGRATORS:
            raise SettingsError(f"unknown integrator {self.integrator!r}; choose one of rk1, rk2, rk3")
        if not (isinstance(self.cfl, (int, float)) and np.isfinite(self.cfl) and 0 < self.cfl <= 1):
            raise SettingsError(f"cfl must be in (0, 1], got {self.cfl}")
        if self.mode not in ("set", "tube"):
            raise SettingsError(f"unknown mode {self.mode!r}; choose 'set' or 'tube'")
        if self.direction not in ("forward", "backward"):
            raise SettingsError(f"unknown direction {self.direction!r}; choose 'forward' or 'backward'")
        if self.dissipation not in ("local", "global"):
            raise SettingsError(f"unknown dissipation {self.dissipation!r}; choose 'local' or 'global'")
        if int(self.box_margin) < 2 * GHOST:
            raise SettingsError(f"box_margin must be at least {2 * GHOST} cells, got {self.box_margin}")


@dataclass
class Solution:
    """Values V(t_k, z) at the output times: `times` (T,), `values` (T, *grid.shape), and solver stats."""

    grid: Grid
    times: np.ndarray
    values: np.ndarray
    settings: Settings
    stats: dict = field(default_factory=dict)

    def occupancy(self, dims=(0, 1), margin: float | None = None, level: float = 0.0) -> Occupancy:
        """The sets {V <= level} projected onto `dims` (min over the other axes) as a `reach.Occupancy`.

        `margin` (units of the chosen axes) buffers every set outward; by default half the largest
        spacing of the two axes, which keeps the occupancy a superset of the exact set in the analytic
        tests (the schemes shrink a front by a fraction of a cell; contour chords cut the rest).
        """
        if margin is None:
            margin = default_margin(self.grid, dims)
        return Occupancy.from_values(self.grid, self.times, self.values, dims=dims, level=level, margin=margin)

    def at(self, t: float) -> np.ndarray:
        """Values at an output time t."""
        i = int(np.argmin(np.abs(self.times - t)))
        if abs(self.times[i] - t) > 1e-9:
            raise ReachError(f"{t} is not an output time; output times are {self.times}")
        return self.values[i]


def default_margin(grid: Grid, dims=(0, 1)) -> float:
    """The outward buffer (same units as the axes) that `Solution.occupancy` applies by default."""
    return 0.5 * float(max(grid.spacing[d] for d in dims))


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
    """One solve's working state: the padded value array, dissipation bounds and the active box."""

    def __init__(self, system, grid, settings, l0):
        self.system, self.grid, self.s = system, grid, settings
        self.nd = grid.ndim
        self.shape = grid.shape
        self.dx = grid.spacing
        self.sign = 1.0 if settings.direction == "forward" else -1.0
        self.kernel = SCHEMES[settings.scheme]
        self.V = np.zeros(tuple(n + 2 * GHOST for n in self.shape))
        self.inner = tuple(slice(GHOST, GHOST + n) for n in self.shape)
        self.V[self.inner] = l0
        alpha = np.asarray(system.dissipation(grid), dtype=float)
        if alpha.shape[0] != self.nd:
            raise ReachError(f"{type(system).__name__}.dissipation gave {alpha.shape[0]} axes for a "
                             f"{self.nd}-D grid")
        self.alpha = np.broadcast_to(alpha, (self.nd,) + self.shape)
        self.alpha_global = self.alpha.reshape(self.nd, -1).max(axis=1)
        self.box = tuple(slice(0, n) for n in self.shape)
        self.stats = {"steps": 0, "stages": 0, "cells_updated": 0, "t_derivatives": 0.0, "t_hamiltonian": 0.0,
                      "t_other": 0.0}

    # -- the active box -----------------------------------------------------------------------------
    def update_box(self):
        if not self.s.active_box:
            self.box = tuple(slice(0, n) for n in self.shape)
            return
        region = tuple(slice(b.start + GHOST, b.stop + GHOST) for b in self.box)
        inside = self.V[region] <= 0.0
        m = self.s.box_margin
        new = []
        for d in range(self.nd):
            n = self.shape[d]
            if self.grid.periodic[d]:
                new.append(slice(0, n))
                continue
            other = tuple(i for i in range(self.nd) if i != d)
            hit = np.flatnonzero(inside.any(axis=other)) if other else np.flatnonzero(inside)
            if len(hit) == 0:
                self.box = None
                return
            lo = self.box[d].start + hit[0] - m
            hi = self.box[d].start + hit[-1] + m + 1
            new.append(slice(max(lo, 0), min(hi, n)))
        self.box = tuple(new)

    # -- the right-hand side -dH on the box ----------------------------------------------------------
    def rhs(self, t):
        s, box, nd = self.s, self.box, self.nd
        t0 = _time.perf_counter()
        edges = [d for d in range(nd) if box[d].start == 0 or box[d].stop == self.shape[d]]
        if edges:
            fill_ghosts(self.V, self.grid.periodic)
        bshape = tuple(b.stop - b.start for b in box)
        pl = np.empty((nd,) + bshape)
        pr = np.empty((nd,) + bshape)
        for d in range(nd):
            sl = tuple(slice(b.start, b.stop + 2 * GHOST) if i == d else slice(b.start + GHOST, b.stop + GHOST)
                       for i, b in enumerate(box))
            ext = np.ascontiguousarray(self.V[sl])
            A = int(np.prod(bshape[:d]))
            B = int(np.prod(bshape[d + 1:]))
            self.kernel(ext.reshape(A, bshape[d] + 2 * GHOST, B), float(self.dx[d]),
                        pl[d].reshape(A, bshape[d], B), pr[d].reshape(A, bshape[d], B))
        t1 = _time.perf_counter()
        p = 0.5 * (pl + pr)
        if self.sign < 0:
            p = -p
        h = np.asarray(self.system.hamiltonian(self.grid, box, t, p), dtype=float)
        t2 = _time.perf_counter()
        if s.dissipation == "local":
            alpha = self.alpha[(slice(None),) + box]
        else:
            alpha = self.alpha_global.reshape((nd,) + (1,) * nd)
        diss = np.sum(alpha * (pr - pl), axis=0)
        out = 0.5 * diss - h
        self.stats["t_derivatives"] += t1 - t0
        self.stats["t_hamiltonian"] += t2 - t1
        self.stats["t_other"] += _time.perf_counter() - t2
        self.stats["stages"] += 1
        self.stats["cells_updated"] += int(np.prod(bshape))
        return np.broadcast_to(out, bshape)

    def max_rate(self):
        """max over the box of sum_i alpha_i / dx_i (1/s): the CFL step is cfl / this."""
        if self.s.dissipation == "global":
            return float(np.sum(self.alpha_global / self.dx))
        a = self.alpha[(slice(None),) + self.box]
        r = np.zeros(a.shape[1:])
        for d in range(self.nd):
            r = r + a[d] / self.dx[d]
        return float(r.max())

    def step(self, t, t_stop):
        """One TVD Runge-Kutta step from t, no further than t_stop; returns the new time."""
        self.update_box()
        if self.box is None:  # the set is empty: nothing can be reached
            return t_stop
        rate = self.max_rate()
        dt = t_stop - t if rate <= 0 else min(self.s.cfl / rate, t_stop - t)
        if t + dt > t_stop - 1e-12 * max(1.0, abs(t_stop)):
            dt = t_stop - t
        region = (slice(None),) * 0 + tuple(slice(b.start + GHOST, b.stop + GHOST) for b in self.box)
        u0 = self.V[region].copy()
        order = _INTEGRATORS[self.s.integrator]
        V = self.V
        if order == 1:
            V[region] = u0 + dt * self.rhs(t)
        elif order == 2:
            u1 = u0 + dt * self.rhs(t)
            V[region] = u1
            V[region] = 0.5 * u0 + 0.5 * (u1 + dt * self.rhs(t + dt))
        else:
            u1 = u0 + dt * self.rhs(t)
            V[region] = u1
            u2 = 0.75 * u0 + 0.25 * (u1 + dt * self.rhs(t + dt))
            V[region] = u2
            V[region] = u0 / 3.0 + 2.0 / 3.0 * (u2 + dt * self.rhs(t + 0.5 * dt))
        if self.s.mode == "tube":
            np.minimum(V[region], u0, out=V[region])
        self.stats["steps"] += 1
        return t + dt


def solve(system, grid: Grid, initial_values, times, settings: Settings | None = None) -> Solution:
    """Solve D_t V + H(z, grad V) = 0 from V(times[0]) = initial_values and return V at every output time.

    system: a `reach.systems.System`; grid: a `reach.Grid`; initial_values: array of grid.shape (the
    initial or target set is {V <= 0}, e.g. a signed distance); times: strictly increasing seconds
    (for backward problems, time elapsed backward from the target). Returns a `Solution` with
    values of shape (len(times), *grid.shape).
    """
    settings = settings or Settings()
    if not isinstance(settings, Settings):
        raise SettingsError(f"settings must be a reach.Settings, got {type(settings).__name__}")
    l0, times = _check_inputs(system, grid, initial_values, times)
    wall = _time.perf_counter()
    st = _Stepper(system, grid, settings, l0)
    out = np.empty((len(times),) + grid.shape)
    out[0] = l0
    t = times[0]
    for k in range(1, len(times)):
        while t < times[k]:
            t = st.step(t, times[k])
        t = times[k]
        out[k] = st.V[st.inner]
    st.stats["wall"] = _time.perf_counter() - wall
    return Solution(grid=grid, times=times, values=out, settings=settings, stats=st.stats)
