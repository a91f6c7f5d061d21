"""The full forward reachable set: every heading allowed (the worst case), as a predictor."""
from __future__ import annotations

import time as _time

import numpy as np

from .bafrs import _check_position, _check_times, check_initial_radius, window_axis
from .errors import GridError, ModelError
from .grid import Grid
from .predictor import Predictor
from .occupancy import Occupancy
from .solver import Settings, default_margin, solve
from .systems import ConstantSpeedHuman


class FullFRSPredictor(Predictor):
    """Every position reachable at `speed` (m/s) in any heading: `predict(position, belief, times) -> Occupancy`.

    The belief is ignored. Solved with the level-set solver on a window of spacing `cell` (m) around the
    person (or on `grid`), from a disk of radius r0 (m), in tube mode (for a free heading the set at t equals
    the tube), buffered by `margin` (m; default `reach.default_margin` for tube mode: half a cell). Its exact answer is the disk of radius
    r0 + speed (t - t0).
    """

    kind = "frs"

    def __init__(self, speed: float, r0: float = 0.1, cell: float = 0.1, pad: float = 0.5, grid: Grid | None = None,
                 settings: Settings | None = None, margin: float | None = None):
        if not (np.isfinite(speed) and speed > 0):
            raise ModelError(f"speed must be positive (m/s), got {speed}")
        if not (np.isfinite(r0) and r0 > 0):
            raise ModelError(f"r0 must be positive (m), got {r0}")
        if not (np.isfinite(cell) and cell > 0):
            raise ModelError(f"cell must be positive (m), got {cell}")
        check_initial_radius(r0, cell if grid is None else max(grid.spacing[:2]))
        self.speed, self.r0, self.cell, self.pad = float(speed), float(r0), float(cell), float(pad)
        self.grid = grid
        self.system = ConstantSpeedHuman(self.speed)
        self.settings = settings or Settings(scheme="weno5", integrator="rk3", mode="tube")
        self.margin = margin
        self.last_timing = {}
        self.last_solution = None

    def grid_for(self, position, horizon: float) -> Grid:
        if self.grid is not None:
            if not self.grid.contains_point(position, dims=(0, 1)):
                raise GridError(f"position {tuple(position)} is outside the predictor's grid")
            return self.grid
        hw = self.r0 + self.speed * horizon + self.pad
        xs = window_axis(position[0], hw, self.cell)
        ys = window_axis(position[1], hw, self.cell)
        return Grid((xs[0], ys[0]), (xs[1], ys[1]), (xs[2], ys[2]))

    def predict(self, position, belief=None, times=None) -> Occupancy:
        """Occupancy over (x, y) at the absolute `times` (s) of a person measured at `position` at times[0]."""
        x = _check_position(position)
        t = _check_times(times)
        t0 = _time.perf_counter()
        grid = self.grid_for(x, t[-1] - t[0])
        sol = solve(self.system, grid, grid.ball(x, self.r0, dims=(0, 1)), t - t[0], self.settings)
        t1 = _time.perf_counter()
        margin = default_margin(grid, (0, 1), self.settings.mode) if self.margin is None else self.margin
        occ = Occupancy.from_values(grid, t, sol.values, dims=(0, 1), margin=margin)
        self.last_solution = sol
        self.last_timing = {"solve": t1 - t0, "contour": _time.perf_counter() - t1, **sol.stats}
        return occ

    def __repr__(self):
        return f"FullFRSPredictor(speed={self.speed}, r0={self.r0})"
