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

The grid ends the computation: probability that moves off it is lost. A set is cut by the grid from the first
output time at which it comes within `reach.grid_edges.EDGE_CELLS` cells of the grid's edge or more than
`LOST_MASS_TOL` of the probability has left the grid; `on_edge` then raises or marks, as for the other
predictors.

The Numba kernels of the propagation are `reach.bayes_kernels`, the threshold of the smallest set
`reach.smallest_mass_set`; their names stay importable from here.
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np

from .angles import TWO_PI
from .bafrs_inputs import _check_position, _check_times
from .bayes_kernels import _advect, _splat_points
from .beliefs import validate_belief_vector
from .contours import contour_set
from .errors import GridError, ModelError, ReachWarning
from .grid import Grid, check_memory
from .grid_edges import apply_edge_policy, check_on_edge, window_pad
from .human_model import HumanModel
from .montecarlo import DEFAULT_HEADING_DT
from .occupancy import Occupancy
from .predictor import Predictor
from .smallest_mass_set import mass_threshold

_TIME_TOL = 1e-9
#: Probability (of a total of one) that may leave the grid before a prediction counts as cut by its edge.
LOST_MASS_TOL = 1e-6
#: Cells by which the smallest `mass` set may reach beyond the reachable disk r0 + v t (bilinear splatting of the
#: start and of each move; measured: at most 1.6 cells at 0.1 m cells, 0.4 at 0.05 m, 0.3 at 0.025 m).
SPLAT_SPREAD = 2.0


class BayesPredictor(Predictor):
    """The Bayesian predictor: `predict(position, belief, times) -> reach.Occupancy` of the smallest sets holding
    `mass` of the predicted position distribution, and `distribution(...)` for the distribution itself.

    Parameters
    ----------
    human : HumanModel
        The person's heading model (K hypotheses, speed in m/s).
    mass : float
        Probability each predicted set holds, in (0, 1).
    grid : Grid, optional
        A non-periodic 2-D (x, y) grid in world coordinates, m. Default: a window centred on the person (on its
        centre point) of spacing `cell` and half-width initial_radius + speed * horizon + margin.
    cell : float
        Spacing of the automatic window, m, > 0.
    margin : float
        Extra half-width of the automatic window, m, >= 0; at least EDGE_CELLS + 1/2 + SPLAT_SPREAD cells are
        used, so the window's edge is never reached.
    dt : float
        Heading redraw period, s, > 0.
    n_headings : int, optional
        Headings per cell, >= 8. Default: enough for the model's narrowest density and for the ring of radius
        v dt to be finer than half a cell.
    initial_radius : float
        The start is uniform on the disk of this radius around the measured position, m; 0 for a point mass.
    on_edge : {"raise", "mark"}
        When a set reaches the grid's edge or probability leaves the grid: raise a
        `reach.TruncatedPredictionError` naming the time and the grid, or mark the occupancy `truncated_from`
        that time.

    Raises
    ------
    ModelError
        When `human` is not a `HumanModel` or a number is out of range (the message names it).
    GridError
        When `grid` is not a non-periodic 2-D `reach.Grid`.

    Notes
    -----
    The sets hold `mass` of the predicted distribution: unlike the reachability predictors, they are not
    guaranteed to contain every reachable position.
    """

    kind = "bayes"

    def __init__(self, human: HumanModel, mass: float = 0.95, grid: Grid | None = None, cell: float = 0.025,
                 margin: float = 0.25, dt: float = DEFAULT_HEADING_DT, n_headings: int | None = None,
                 initial_radius: float = 0.1, on_edge: str = "raise"):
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
        self.on_edge = check_on_edge(on_edge)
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
        # bilinear splatting spreads the smallest `mass` set up to about two cells beyond the reachable disk
        half = self.initial_radius + self.human.speed * horizon + window_pad(self.margin, self.cell, SPLAT_SPREAD)
        n_half = max(3, math.ceil(half / self.cell))
        check_memory(8.0 * (2 * n_half + 1) ** 2, f"the window of a {horizon:g} s Bayesian prediction "
                                                   f"(one float64 array)")
        extent = n_half * self.cell
        return Grid(tuple(position - extent), tuple(position + extent), (2 * n_half + 1, 2 * n_half + 1))

    def _headings_count(self, spacing: np.ndarray) -> int:
        if self.n_headings is not None:
            return self.n_headings
        ring = TWO_PI * self.human.speed * self.dt / (0.5 * float(spacing.min()))
        scale = getattr(self.human, "min_angular_scale", None)
        narrow = 6.0 / scale if scale else 64
        n = math.ceil(max(32, ring, narrow) / 8.0) * 8
        return min(n, 720)

    def _initial(self, grid: Grid, position: np.ndarray) -> np.ndarray:
        x0, y0 = grid.lo
        dx, dy = grid.spacing
        out = np.zeros(grid.shape)
        r0 = self.initial_radius
        if r0 > 0:
            step = min(dx, dy) / 4
            k = math.ceil(r0 / step)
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
        """(position (2,), belief (K,), times (T,)) checked as for the other predictors: ModelError otherwise."""
        pos = _check_position(position)
        b = validate_belief_vector(belief, self.human.n_lambda)
        return pos, b, _check_times(times)

    # -- the distribution -------------------------------------------------------------------------------------
    def distribution(self, position, belief, times):
        """The predicted position distribution.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position (x, y) measured at times[0], m.
        belief : array_like, shape (K,)
            Current belief over the hypotheses (non-negative, summing to 1).
        times : array_like, shape (T,)
            Absolute times, s, strictly increasing; the prediction starts at times[0].

        Returns
        -------
        grid : Grid
            The (x, y) grid of the distribution.
        probs : numpy.ndarray, shape (T, nx, ny)
            probs[k] is the probability mass of each grid cell at times[k] (density = probs / cell area, 1/m^2),
            the belief mixture of `per_lambda`.
        per_lambda : numpy.ndarray, shape (K, T, nx, ny)
            The distribution given each hypothesis λ.

        Raises
        ------
        ModelError
            When the position, belief or times are malformed.

        Warns
        -----
        ReachWarning
            When more than LOST_MASS_TOL of the probability left the grid.
        """
        grid, probs, per_lambda, lost = self._distribution(position, belief, times)
        if np.any(lost > LOST_MASS_TOL):
            warnings.warn(f"BayesPredictor: up to {float(np.max(lost)):.3g} of the probability left the grid "
                          f"{grid}", ReachWarning, stacklevel=2)
        return grid, probs, per_lambda

    def _distribution(self, position, belief, times):
        """distribution(...) and the probability lost off the grid by each time (T,)."""
        pos, b, t = self._check_inputs(position, belief, times)
        horizon = float(t[-1] - t[0])
        grid = self._grid_for(pos, horizon)
        n_h = self._headings_count(grid.spacing)
        check_memory(8.0 * grid.size * self.human.n_lambda * (len(t) + n_h + 2) + 8.0 * grid.size * (len(t) + 4),
                     f"a Bayesian prediction over {horizon:g} s with {n_h} headings on {grid}")
        per_lambda, lost = self._propagate(grid, pos, t)
        probs = np.tensordot(b, per_lambda, axes=(0, 0))
        return grid, probs, per_lambda, b @ lost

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
        n_steps = math.floor((t[-1] - t[0]) / self.dt + _TIME_TOL)
        out = np.empty((n_k, len(t)) + grid.shape)
        lost_out = np.zeros((n_k, len(t)))
        scratch = np.empty(grid.shape)
        for k in range(n_k):
            current = start.copy()
            lost = 0.0
            step_index = 0
            for i, ti in enumerate(t):
                target = math.floor((ti - t[0]) / self.dt + _TIME_TOL)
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
        """The smallest sets holding `mass` of the predicted distribution at each time.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position (x, y) measured at times[0], m.
        belief : array_like, shape (K,)
            Current belief over the K hypotheses (non-negative, summing to 1).
        times : array_like, shape (T,)
            Absolute times, s, strictly increasing; times[0] is the time of the measurement.

        Returns
        -------
        Occupancy
            One (x, y) polygon set (m) per time: the cells whose probability is at least `mass_threshold`.

        Raises
        ------
        ModelError
            When the position, belief or times are malformed.
        TruncatedPredictionError
            With ``on_edge="raise"``, when a set reaches the grid's edge or probability leaves the grid.
        """
        grid, probs, _, lost = self._distribution(position, belief, times)
        t = _check_times(times)
        t0 = time.perf_counter()
        x, y = grid.axes
        eps = np.array([mass_threshold(p, self.mass) for p in probs])
        sets = [contour_set(x, y, e - p, level=0.0) for e, p in zip(eps, probs)]
        occupancy = Occupancy(t, sets)
        self.last_timing["t_contour"] = time.perf_counter() - t0
        self.last_timing["lost_mass"] = float(np.max(lost))
        # cut by the grid: the set comes near its edge, or probability has left it
        near = Occupancy.first_edge_time(grid, t, eps[:, None, None] - probs, dims=(0, 1))
        gone = np.flatnonzero(lost > LOST_MASS_TOL)
        cuts = [c for c in (near, float(t[gone[0]]) if len(gone) else None) if c is not None]
        return apply_edge_policy(occupancy, min(cuts) if cuts else None, grid, self.on_edge, repr(self))

    def thresholds(self, position, belief, times) -> np.ndarray:
        """The cell probability bounding each predicted set.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position (x, y) measured at times[0], m.
        belief : array_like, shape (K,)
            Current belief over the hypotheses.
        times : array_like, shape (T,)
            Absolute times, s, strictly increasing.

        Returns
        -------
        numpy.ndarray, shape (T,)
            ε per time (a probability per cell; density = ε / cell area, 1/m^2).
        """
        _, probs, _ = self.distribution(position, belief, times)
        return np.array([mass_threshold(p, self.mass) for p in probs])
