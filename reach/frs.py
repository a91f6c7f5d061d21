"""The full forward reachable set: every heading allowed (the worst case), as a predictor."""
from __future__ import annotations

import time as _time

import numpy as np

from .bafrs_inputs import _check_position, _check_times
from .bafrs_window import check_initial_radius, window_axis
from .errors import GridError, ModelError
from .grid import Grid, check_memory, solve_bytes
from .grid_edges import apply_edge_policy, check_on_edge, window_pad
from .occupancy import Occupancy
from .reach_disk import clip_to_reach
from .predictor import Predictor
from .solver import Settings, default_margin, solve
from .systems import ConstantSpeedHuman


class FullFRSPredictor(Predictor):
    """Every position reachable at `speed` (m/s) in any heading: `predict(position, belief, times) -> Occupancy`.

    The belief is ignored. Solved with the level-set solver on a window around the person (or on `grid`),
    from a disk of radius r0, in tube mode (for a free heading the set at t equals the tube). Its exact answer
    is the disk of radius r0 + speed (t - t0).

    Parameters
    ----------
    speed : float
        The person's maximum speed, m/s, > 0.
    r0 : float
        Radius of the initial disk around the measured position, m, > 0, at least half a cell's diagonal.
    cell : float
        Spacing of the automatic window, m, > 0.
    pad : float
        Extra half-width of the automatic window, m, >= 0 (it is padded so that the set never reaches its edge).
    grid : Grid, optional
        A fixed 2-D (x, y) grid in world coordinates (m); default an automatic window per prediction.
    settings : Settings, optional
        Solver settings; default WENO5, RK3, tube mode.
    margin : float, optional
        Outward buffer of every set, m; default `reach.default_margin` for tube mode (half a cell).
    on_edge : {"raise", "mark"}
        When the set reaches the edge of the grid (within `reach.grid_edges.EDGE_CELLS` cells), where the person
        may be outside it: raise a `reach.TruncatedPredictionError` naming the time and the grid, or mark the
        occupancy `truncated_from` that time.
    clip : bool
        Intersect every set with the exact disk (`reach.clip_to_reach`).

    Raises
    ------
    ModelError
        When `speed`, `r0`, `cell` or `pad` is out of range.
    GridError
        When `r0` is too small for the grid spacing.
    """

    kind = "frs"

    def __init__(self, speed: float, r0: float = 0.1, cell: float = 0.1, pad: float = 0.5, grid: Grid | None = None,
                 settings: Settings | None = None, margin: float | None = None, on_edge: str = "raise",
                 clip: bool = True):
        if not (np.isfinite(speed) and speed > 0):
            raise ModelError(f"speed must be positive (m/s), got {speed}")
        if not (np.isfinite(r0) and r0 > 0):
            raise ModelError(f"r0 must be positive (m), got {r0}")
        if not (np.isfinite(cell) and cell > 0):
            raise ModelError(f"cell must be positive (m), got {cell}")
        check_initial_radius(r0, cell if grid is None else max(grid.spacing[:2]))
        if not (np.isfinite(pad) and pad >= 0):
            raise ModelError(f"pad must be finite and non-negative (m), got {pad}")
        self.on_edge = check_on_edge(on_edge)
        self.speed, self.r0, self.cell, self.pad = float(speed), float(r0), float(cell), float(pad)
        self.grid = grid
        self.system = ConstantSpeedHuman(self.speed)
        self.settings = settings or Settings(scheme="weno5", integrator="rk3", mode="tube")
        self.margin = margin
        self.clip = bool(clip)
        self.last_timing = {}
        self.last_solution = None

    def grid_for(self, position, horizon: float) -> Grid:
        """The (x, y) grid used for a prediction.

        Parameters
        ----------
        position : array_like, shape (2,)
            Measured position (x, y), m.
        horizon : float
            Prediction horizon, s.

        Returns
        -------
        Grid
            The fixed `grid` when one was given, otherwise the automatic window around `position`.

        Raises
        ------
        GridError
            When `position` lies outside the fixed grid or the window would exceed the memory limit.
        """
        if self.grid is not None:
            if not self.grid.contains_point(position, dims=(0, 1)):
                raise GridError(f"position {tuple(position)} is outside the predictor's grid")
            return self.grid
        hw = self.r0 + self.speed * horizon + window_pad(self.pad, self.cell)
        xs = window_axis(position[0], hw, self.cell)
        ys = window_axis(position[1], hw, self.cell)
        check_memory(8.0 * xs[2] * ys[2], f"the {xs[2]} x {ys[2]} window of a {horizon:g} s full-FRS prediction "
                                          f"(one float64 array)")
        return Grid((xs[0], ys[0]), (xs[1], ys[1]), (xs[2], ys[2]))

    def predict(self, position, belief=None, times=None) -> Occupancy:
        """Every position the person can reach by each time.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position (x, y) measured at times[0], m.
        belief : object, optional
            Ignored (accepted so that every predictor has the same call).
        times : array_like, shape (T,)
            Absolute times, s, strictly increasing, T >= 2; times[0] is the time of the measurement.

        Returns
        -------
        Occupancy
            One (x, y) polygon set (m) per time, containing the disk of radius r0 + speed (t - times[0]).

        Raises
        ------
        ModelError
            When the position or times are malformed.
        GridError
            When the position lies outside a fixed grid or the arrays would exceed the memory limit.
        TruncatedPredictionError
            With ``on_edge="raise"``, when a set reaches the edge of the grid.
        """
        x = _check_position(position)
        t = _check_times(times)
        t0 = _time.perf_counter()
        grid = self.grid_for(x, t[-1] - t[0])
        check_memory(solve_bytes(grid, len(t)), f"a full-FRS prediction over {t[-1] - t[0]:g} s on {grid}")
        sol = solve(self.system, grid, grid.ball(x, self.r0, dims=(0, 1)), t - t[0], self.settings)
        t1 = _time.perf_counter()
        margin = default_margin(grid, (0, 1), self.settings.mode) if self.margin is None else self.margin
        occ = Occupancy.from_values(grid, t, sol.values, dims=(0, 1), margin=margin)
        if self.clip:
            occ = clip_to_reach(occ, x, self.r0, self.speed)
        self.last_solution = sol
        self.last_timing = {"solve": t1 - t0, "contour": _time.perf_counter() - t1, **sol.stats}
        edge = Occupancy.first_edge_time(grid, t, sol.values, dims=(0, 1))
        return apply_edge_policy(occ, edge, grid, self.on_edge, repr(self))

    def __repr__(self):
        return f"FullFRSPredictor(speed={self.speed}, r0={self.r0})"
