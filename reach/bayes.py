"""The Bayesian baseline predictor: the person's position distribution on a grid, and its smallest 95 % sets.

The person redraws a heading from P(u | x; λ) every `dt` seconds (default 0.1 s, like the Monte-Carlo
sampler) and walks with it at the model's speed. For each hypothesis λ the distribution of positions is
propagated exactly in that discrete-time model up to the grid: every cell's mass splits over `n_headings`
headings with the cell's own heading probabilities, each part moves by v dt along its heading and is
split bilinearly over the four cells around where it lands. The chains are mixed by the belief, which is
exact for a λ that does not change (P(x_t) = sum_λ P(λ) P(x_t | λ)). Between steps the heading is held, so an
output time between two steps is a partial move of the earlier step's distribution.

The set at a time is the smallest one holding `mass` of the probability: {p >= ε}, ε the cell value at which
the mass of the cells sorted by decreasing value first reaches `mass`, outlined by `reach.contour_set`.
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np
from numba import njit

from .beliefs import validate_belief
from .errors import GridError, ModelError
from .grid import Grid
from .models import TWO_PI, HumanModel, as_positions
from .montecarlo import DEFAULT_HEADING_DT
from .predictor import Predictor
from .occupancy import Occupancy, contour_set

_TIME_TOL = 1e-9


@njit(cache=True)
def _advect(mass, weights, di, dj, fx, fy, out):
    """One move of every cell's mass along every heading with bilinear splatting; returns the mass that left.

    mass (nx, ny); weights (nx, ny, H) the heading probabilities of each cell (rows sum to one); the move along
    heading h is (di[h] + fx[h], dj[h] + fy[h]) cells, with 0 <= fx, fy < 1. `out` (nx, ny) is overwritten.
    """
    nx, ny = mass.shape
    n_h = weights.shape[2]
    out[:, :] = 0.0
    lost = 0.0
    for i in range(nx):
        for j in range(ny):
            m = mass[i, j]
            if m == 0.0:
                continue
            for h in range(n_h):
                w = m * weights[i, j, h]
                if w == 0.0:
                    continue
                i0 = i + di[h]
                j0 = j + dj[h]
                ax = fx[h]
                ay = fy[h]
                for ci in range(2):
                    ii = i0 + ci
                    wx = ax if ci == 1 else 1.0 - ax
                    for cj in range(2):
                        jj = j0 + cj
                        part = w * wx * (ay if cj == 1 else 1.0 - ay)
                        if 0 <= ii < nx and 0 <= jj < ny:
                            out[ii, jj] += part
                        else:
                            lost += part
    return lost


@njit(cache=True)
def _splat_points(px, py, w, x0, y0, dx, dy, out):
    """Add point masses w at (px, py) (metres) bilinearly onto the grid with origin (x0, y0) and spacing (dx, dy)."""
    nx, ny = out.shape
    for n in range(px.shape[0]):
        fx = (px[n] - x0) / dx
        fy = (py[n] - y0) / dy
        i0 = int(math.floor(fx))
        j0 = int(math.floor(fy))
        ax = fx - i0
        ay = fy - j0
        for ci in range(2):
            for cj in range(2):
                ii = i0 + ci
                jj = j0 + cj
                if 0 <= ii < nx and 0 <= jj < ny:
                    out[ii, jj] += w[n] * (ax if ci == 1 else 1.0 - ax) * (ay if cj == 1 else 1.0 - ay)


def mass_threshold(probs, mass: float) -> float:
    """ε such that {probs >= ε} is the smallest set of cells holding `mass` (of a total of one): the value at
    which the cumulative sum of the values sorted in decreasing order first reaches `mass`.

    If the cells hold less than `mass` in total (mass left the grid), ε is the smallest positive value (the
    whole support).
    """
    p = np.sort(np.asarray(probs, dtype=float).ravel())[::-1]
    cum = np.cumsum(p)
    k = int(np.searchsorted(cum, mass * (1 - 1e-12)))
    if k >= len(p):
        positive = p[p > 0]
        return float(positive[-1]) if len(positive) else 0.0
    return float(p[k])


class BayesPredictor(Predictor):
    """The Bayesian predictor: `predict(position, belief, times) -> reach.Occupancy` of the smallest sets holding
    `mass` of the predicted position distribution, and `distribution(...)` for the distribution itself.

    human: a `HumanModel`; mass in (0, 1); grid: a 2-D `reach.Grid` in world metres, or None for a window
    centred on the person (half-width initial_radius + speed * horizon + margin, spacing `cell` m, the person
    on its centre point); dt: the heading redraw period (s); n_headings: headings per cell (default: enough
    for the model's narrowest density and for the ring of radius v dt to be finer than half a cell);
    initial_radius: the start is uniform on this disk (m), 0 for a point mass.
    """

    kind = "bayes"

    def __init__(self, human: HumanModel, mass: float = 0.95, grid: Grid | None = None, cell: float = 0.025,
                 margin: float = 0.25, dt: float = DEFAULT_HEADING_DT, n_headings: int | None = None,
                 initial_radius: float = 0.1):
        if not isinstance(human, HumanModel):
            raise ModelError(f"human must be a HumanModel, got {human!r}")
        if not (np.ndim(mass) == 0 and np.isfinite(mass) and 0 < mass < 1):
            raise ModelError(f"mass must lie strictly between 0 and 1, got {mass!r}")
        if grid is not None and (not isinstance(grid, Grid) or grid.ndim != 2 or any(grid.periodic)):
            raise GridError(f"grid must be a non-periodic 2-D reach.Grid over (x, y), got {grid!r}")
        for name, value in (("cell", cell), ("dt", dt)):
            if not (np.ndim(value) == 0 and np.isfinite(value) and value > 0):
                raise ModelError(f"{name} must be positive, got {value!r}")
        for name, value in (("margin", margin), ("initial_radius", initial_radius)):
            if not (np.ndim(value) == 0 and np.isfinite(value) and value >= 0):
                raise ModelError(f"{name} must be finite and non-negative (m), got {value!r}")
        if n_headings is not None and (not isinstance(n_headings, (int, np.integer)) or n_headings < 8):
            raise ModelError(f"n_headings must be an integer >= 8, got {n_headings!r}")
        self.human = human
        self.mass = float(mass)
        self.grid = grid
        self.cell = float(cell)
        self.margin = float(margin)
        self.dt = float(dt)
        self.n_headings = None if n_headings is None else int(n_headings)
        self.initial_radius = float(initial_radius)
        # seconds spent in the last call by stage: t_likelihood, t_propagate, t_contour (diagnostics only)
        self.last_timing: dict = {}

    def __repr__(self):
        return (f"BayesPredictor({self.human!r}, mass={self.mass:g}, dt={self.dt:g}, cell={self.cell:g}, "
                f"initial_radius={self.initial_radius:g})")

    # -- set-up ----------------------------------------------------------------------------------------------
    def _grid_for(self, position: np.ndarray, horizon: float) -> Grid:
        if self.grid is not None:
            if not self.grid.contains_point(position):
                raise GridError(f"position {position.tolist()} is outside the predictor's grid {self.grid}")
            return self.grid
        half = self.initial_radius + self.human.speed * horizon + self.margin
        n_half = max(3, int(math.ceil(half / self.cell)))
        extent = n_half * self.cell
        return Grid(tuple(position - extent), tuple(position + extent), (2 * n_half + 1, 2 * n_half + 1))

    def _headings_count(self, spacing: np.ndarray) -> int:
        if self.n_headings is not None:
            return self.n_headings
        ring = TWO_PI * self.human.speed * self.dt / (0.5 * float(spacing.min()))
        scale = getattr(self.human, "min_angular_scale", None)
        narrow = 6.0 / scale if scale else 64
        n = int(math.ceil(max(32, ring, narrow) / 8.0)) * 8
        return min(n, 720)

    def _initial(self, grid: Grid, position: np.ndarray) -> np.ndarray:
        x0, y0 = grid.lo
        dx, dy = grid.spacing
        out = np.zeros(grid.shape)
        r0 = self.initial_radius
        if r0 > 0:
            step = min(dx, dy) / 4
            k = int(math.ceil(r0 / step))
            offs = step * np.arange(-k, k + 1)
            ox, oy = np.meshgrid(offs, offs, indexing="ij")
            inside = ox ** 2 + oy ** 2 <= r0 ** 2
            px, py = position[0] + ox[inside], position[1] + oy[inside]
        else:
            px, py = position[:1], position[1:]
        w = np.full(len(px), 1.0 / len(px))
        _splat_points(np.ascontiguousarray(px, dtype=float), np.ascontiguousarray(py, dtype=float), w,
                      x0, y0, dx, dy, out)
        return out

    def _check_inputs(self, position, belief, times):
        pos = as_positions(position, "position")
        if len(pos) != 1:
            raise ModelError(f"position must be one (x, y) point, got {np.asarray(position).tolist()}")
        b = validate_belief(belief, self.human.n_lambda)
        if b.ndim != 1:
            raise ModelError(f"belief must be one vector of {self.human.n_lambda} entries, got shape {b.shape}")
        t = np.asarray(times, dtype=float).reshape(-1)
        if len(t) < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ModelError(f"times must be finite and strictly increasing (seconds), got {times!r}")
        return pos[0], b, t

    # -- the distribution -------------------------------------------------------------------------------------
    def distribution(self, position, belief, times):
        """The predicted position distribution: (grid, probs (T, nx, ny), per_lambda (K, T, nx, ny)).

        probs[k] is the probability mass of each grid cell at times[k] (density = probs / cell area), the belief
        mixture of per_lambda, the distribution given each λ. times are absolute seconds; the prediction
        starts at times[0] from `position` (metres).
        """
        pos, b, t = self._check_inputs(position, belief, times)
        horizon = float(t[-1] - t[0])
        grid = self._grid_for(pos, horizon)
        per_lambda, lost = self._propagate(grid, pos, t)
        probs = np.tensordot(b, per_lambda, axes=(0, 0))
        if self.grid is not None and np.any(b @ lost > 1e-9):
            warnings.warn(f"BayesPredictor: up to {float(np.max(b @ lost)):.3g} of the probability left the grid "
                          f"{grid}", stacklevel=2)
        return grid, probs, per_lambda

    def _propagate(self, grid: Grid, pos: np.ndarray, t: np.ndarray):
        """Per-λ distributions at the times (K, T, nx, ny) and the mass lost off the grid (K, T)."""
        model = self.human
        n_k = model.n_lambda
        dx, dy = grid.spacing
        n_h = self._headings_count(grid.spacing)
        headings = -math.pi + (np.arange(n_h) + 0.5) * (TWO_PI / n_h)
        t_start = time.perf_counter()
        gx, gy = grid.mesh()
        cells = np.stack([gx.ravel(), gy.ravel()], axis=1)
        # only cells the person can reach (plus the splatting's cell) ever hold mass
        reach_radius = self.initial_radius + model.speed * (t[-1] - t[0]) + 2.0 * float(grid.spacing.max())
        reachable = np.nonzero(np.hypot(cells[:, 0] - pos[0], cells[:, 1] - pos[1]) <= reach_radius)[0]
        lik = model.likelihood(headings, cells[reachable])  # (R, H, K)
        norm = lik.sum(axis=1, keepdims=True)
        lik = np.where(norm > 0, lik / np.where(norm > 0, norm, 1.0), 1.0 / n_h)
        weights = np.full((n_k, len(cells), n_h), 1.0 / n_h)
        weights[:, reachable, :] = np.moveaxis(lik, 2, 0)
        weights = weights.reshape((n_k,) + grid.shape + (n_h,))

        def offsets(distance):
            ox = distance * np.cos(headings) / dx
            oy = distance * np.sin(headings) / dy
            di, dj = np.floor(ox), np.floor(oy)
            return di.astype(np.int64), dj.astype(np.int64), ox - di, oy - dj

        t_lik = time.perf_counter()
        full_step = offsets(model.speed * self.dt)
        start = self._initial(grid, pos)
        n_steps = int(math.floor((t[-1] - t[0]) / self.dt + _TIME_TOL))
        out = np.empty((n_k, len(t)) + grid.shape)
        lost_out = np.zeros((n_k, len(t)))
        scratch = np.empty(grid.shape)
        for k in range(n_k):
            current = start.copy()
            lost = 0.0
            step_index = 0
            for i, ti in enumerate(t):
                target = int(math.floor((ti - t[0]) / self.dt + _TIME_TOL))
                while step_index < min(target, n_steps):
                    nxt = np.empty(grid.shape)
                    lost += _advect(current, weights[k], *full_step, nxt)
                    current = nxt
                    step_index += 1
                tau = ti - (t[0] + step_index * self.dt)
                if tau <= _TIME_TOL:
                    out[k, i] = current
                    lost_out[k, i] = lost
                else:
                    lost_out[k, i] = lost + _advect(current, weights[k], *offsets(model.speed * tau), scratch)
                    out[k, i] = scratch
        self.last_timing = {"t_likelihood": t_lik - t_start, "t_propagate": time.perf_counter() - t_lik}
        return out, lost_out

    # -- the sets ---------------------------------------------------------------------------------------------
    def predict(self, position, belief, times) -> Occupancy:
        """The smallest sets holding `mass` of the predicted distribution at each time, as a `reach.Occupancy`."""
        grid, probs, _ = self.distribution(position, belief, times)
        t0 = time.perf_counter()
        x, y = grid.axes
        sets = []
        for p in probs:
            eps = mass_threshold(p, self.mass)
            sets.append(contour_set(x, y, eps - p, level=0.0))
        occupancy = Occupancy(np.asarray(times, dtype=float).reshape(-1), sets)
        self.last_timing["t_contour"] = time.perf_counter() - t0
        return occupancy

    def thresholds(self, position, belief, times) -> np.ndarray:
        """ε per time (T,): the cell probability bounding each set (density = ε / cell area)."""
        _, probs, _ = self.distribution(position, belief, times)
        return np.array([mass_threshold(p, self.mass) for p in probs])
