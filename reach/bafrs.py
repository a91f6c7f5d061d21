"""The belief-augmented forward reachable set (BA-FRS) of a person: `BAFRSPredictor`.

The joint (position, belief) dynamics and their Hamiltonian are `reach.bafrs_system.BAFRSSystem` (kernels in
`reach.bafrs_kernels`); this module sets up the grid of a prediction, solves, and projects the solution onto
(x, y) as a `reach.Occupancy`. The initial values are `reach.bafrs_initial_values`, the belief allowance
`reach.bafrs_belief_margins`, the automatic window `reach.bafrs_window`, the default belief grid and narrow
band `reach.bafrs_defaults` and the argument checks `reach.bafrs_inputs`; their names are importable from here too.
"""
from __future__ import annotations

import time as _time
import warnings

import numpy as np

from .bafrs_belief_margins import BAFRSBeliefMargins
from .bafrs_defaults import (
    DEFAULT_BAND_BELIEF,
    DEFAULT_BAND_BELIEF_EDGES,
    DEFAULT_BAND_XY,
    DEFAULT_BAND_XY_EDGES,
    UNIFORM_BAND,
    UNIFORM_BAND_EDGES,
    default_band_settings,
    default_belief_cells,
    default_belief_estimate,
)
from .bafrs_initial_values import VALUE_CAP_CELLS, BAFRSInitialValues
from .bafrs_inputs import _check_position, _check_times, _non_negative
from .bafrs_system import BAFRSSystem
from .bafrs_window import check_initial_radius, window_axis
from .belief_resolution import (
    BELIEF_ESTIMATES,
    BELIEF_LAG_RATE,
    belief_allowance,
    halved_allowance,
    halved_belief_grid,
)
from .beliefs import validate_belief_vector
from .circumscribed import circumscribed_disk, grown, grown_simplified
from .errors import GridError, ModelError, ReachWarning
from .grid import Grid, check_memory, solve_bytes
from .grid_edges import apply_edge_policy, check_on_edge, window_pad
from .lost_parts import first_lost_part
from .occupancy import Occupancy
from .predictor import Predictor
from .reach_disk import clip_to_reach
from .solver import Settings, default_margin, solve
from .xy_margin import belief_buffers, check_xy_margin, xy_margin

# the names that lived here before the module was split by idea, importable from here as before (reach.frs,
# reach.bayes, reach.cv, reach.cache and reach.analysis import some of them from here)
__all__ = ["BELIEF_ESTIMATES", "BELIEF_LAG_RATE", "DEFAULT_BAND_BELIEF", "DEFAULT_BAND_BELIEF_EDGES", "DEFAULT_BAND_XY",
           "DEFAULT_BAND_XY_EDGES", "UNIFORM_BAND", "UNIFORM_BAND_EDGES", "VALUE_CAP_CELLS", "BAFRSBeliefMargins",
           "BAFRSInitialValues", "BAFRSPredictor", "BAFRSSystem", "_check_position", "_check_times", "_non_negative",
           "belief_allowance", "check_initial_radius", "default_band_settings", "halved_allowance",
           "halved_belief_grid", "window_axis"]


class BAFRSPredictor(BAFRSInitialValues, BAFRSBeliefMargins, Predictor):
    """Predicts where a person can be with the BA-FRS: `predict(position, belief, times) -> Occupancy`.

    Parameters
    ----------
    human : HumanModel
        The person's heading model (K = `human.n_lambda` hypotheses, speed in m/s; with a `min_speed` below
        `speed` the person walks at any speed in [min_speed, speed]).
    delta : float
        Density threshold δ >= 0, 1/rad (δ = 0 gives the full FRS).
    gamma : float
        Observation rate γ >= 0, 1/s.
    grid : Grid, optional
        A fixed (x, y, P_1..P_{K-1}) grid in world coordinates (m, then probabilities). Default: for each
        prediction a window of spacing `cell` centred on the person, of half-width
        r0 + speed * horizon + `pad`, times `belief_cells` points per belief axis over [0, 1].
    cell : float
        Spacing of the automatic window, m, > 0.
    pad : float
        Extra half-width of the automatic window, m; at least EDGE_CELLS + 1/2 cells are used, so the
        prediction never reaches the window's edge.
    belief_cells : int, optional
        Points per belief axis of the automatic window, >= 5. Default (`reach.bafrs_defaults.default_belief_cells`):
        61 for two hypotheses, 41 for three or more (the belief grid has belief_cells^(K-1) points per (x, y)
        cell).
    r0 : float
        Radius of the initial disk around the measured position, m, > 0, at least half a cell's diagonal.
    belief_halfwidth : float
        Half-width of the initial belief box around the current belief (probability), > 0.
    n_headings : int
        Headings sampled on [-π, π), >= 8.
    intrinsic : MixingToward, optional
        An intrinsic belief change; default none.
    settings : Settings, optional
        Solver settings. Default: WENO5, RK2, set mode, local dissipation, box margin 8 and the per-axis narrow
        band of `default_band_settings` (7 cells along x and y; along each belief axis 10 cells on up to 41 belief
        points, in proportion beyond: 15 on 61).
    belief_scale : float, optional
        m per unit of probability by which belief offsets are scaled in the initial values; default one belief
        cell to one position cell.
    margin : float, optional
        Outward buffer of every set for the (x, y) resolution, m; default the margin of `xy_margin`.
    xy_margin : {"cell", "shared"}
        How the (x, y) resolution is covered (`reach.xy_margin`): "cell" grows every set by one xy cell in set
        mode, half a cell in tube mode (`reach.default_margin`), then by the belief allowance; "shared" grows the
        set at each time by the larger of that cell margin and `reach.xy_margin.XY_SHARED_CELLS` cells (0.3 in set
        mode; in tube mode half a cell, the same as "cell") plus the belief allowance. "shared" is smaller where
        the allowance is large, but does not cover the measured xy lag on every configuration
        (benchmarks/study_bafrs_xy_margin.py; guide page "BA-FRS numerics", section "The xy margin"): "cell" is
        the safe default. Ignored when `margin` is given.
    belief_margin : float, optional
        Outward buffer of the set at each time for the belief resolution, m, on top of `margin`. Default: with
        the default `margin`, the allowance of `belief_estimate` (a coarse belief grid's set falls short of the
        converged one); with a `margin` given, none (the given margin is the whole buffer, so ``margin=0`` gives
        the raw zero level sets). A number gives that buffer at every time after the measurement (0: none).
    belief_estimate : {"least", "halved", "bound"}, optional
        The default belief allowance (default `reach.bafrs_defaults.default_belief_estimate`: "least" for two
        hypotheses, "bound" for three or more). "halved" estimates the lag from a second solve at half the belief
        resolution (`reach.belief_resolution.halved_allowance`; the second solve costs a third to a half of the
        prediction's own); "bound" is the worst-model bound `belief_allowance`, growing with the time since
        the measurement and the belief spacing whatever the case's lag; "least" the smaller of the two at each
        time (never larger than the bound, for 1.25-1.7 times the CPU time of the bound). On a grid whose halved
        belief axes would have fewer than `reach.belief_resolution.HALVED_MIN_CELLS` points (fewer than 21 belief
        cells) all three are the bound. Why these defaults: docs/guide/bafrs_numerics.md, "The belief
        resolution".
    belief_lag_rate : float
        The convergence rate of the bound (see `belief_allowance`), >= 0; default
        `reach.belief_resolution.BELIEF_LAG_RATE`, which bounds the rates measured over the shipped configurations.
    on_edge : {"raise", "mark"}
        When the (x, y) projection reaches the edge of the grid (within `reach.grid_edges.EDGE_CELLS` cells):
        raise a `reach.TruncatedPredictionError` naming the time and the grid, or mark the occupancy
        `truncated_from` that time.
    clip : bool
        Intersect every set with the exact full FRS, the disk of radius r0 + speed (t - t0) around the
        measurement (`reach.clip_to_reach`): it removes no reachable position, only the margin where the set
        reaches that disk.

    Raises
    ------
    ModelError
        When `human` is not a reach human model, or a number is out of range (the message names it).
    GridError
        When `r0` is too small for the grid spacing.

    Notes
    -----
    The initial set is the disk of radius r0 around the measured position times the belief box of
    half-width `belief_halfwidth` around the current belief (clipped to [0, 1]), grown by half a belief cell on
    each side and at least two cells wide, so that every node of the box lies at least half a cell inside. The occupancy is the projection onto (x, y) by a
    minimum over the belief axes, buffered outward by `margin` and, at each time, by the belief allowance
    (`belief_margin`). At a time where the BA-FRS is empty (no
    δ-likely heading), and from the time its set vanished numerically or a part of its (x, y) set has no
    successor (`reach.lost_parts.first_lost_part`), the full FRS disk is used instead, with a
    `reach.ReachWarning`: the answer is never
    empty.
    """

    kind = "bafrs"

    def __init__(self, human, delta: float, gamma: float = 1.0, grid: Grid | None = None, cell: float = 0.1,
                 pad: float = 0.5, belief_cells: int | None = None, r0: float = 0.1, belief_halfwidth: float = 0.2,
                 n_headings: int = 72, intrinsic=None, settings: Settings | None = None,
                 belief_scale: float | None = None, margin: float | None = None, on_edge: str = "raise",
                 clip: bool = True, belief_margin: float | None = None,
                 belief_lag_rate: float = BELIEF_LAG_RATE, belief_estimate: str | None = None,
                 xy_margin: str = "cell"):
        self.on_edge = check_on_edge(on_edge)
        self.xy_margin = check_xy_margin(xy_margin)
        if not hasattr(human, "likelihood") or not hasattr(human, "n_lambda"):
            raise ModelError(f"human must be a reach human model with a likelihood, got {type(human).__name__}")
        belief_cells = default_belief_cells(human.n_lambda) if belief_cells is None else belief_cells
        belief_estimate = default_belief_estimate(human.n_lambda) if belief_estimate is None else belief_estimate
        if not (np.isfinite(delta) and delta >= 0):
            raise ModelError(f"delta must be a non-negative density threshold (1/rad), got {delta}")
        if not (np.isfinite(gamma) and gamma >= 0):
            raise ModelError(f"gamma must be a non-negative observation rate (1/s), got {gamma}")
        for name, val in (("cell", cell), ("r0", r0), ("belief_halfwidth", belief_halfwidth)):
            if not (np.isfinite(val) and val > 0):
                raise ModelError(f"{name} must be positive, got {val}")
        if int(belief_cells) < 5:
            raise ModelError(f"belief_cells must be at least 5, got {belief_cells}")
        belief_margin = None if belief_margin is None else _non_negative("belief_margin", belief_margin, "m")
        belief_lag_rate = _non_negative("belief_lag_rate", belief_lag_rate, "dimensionless")
        if not isinstance(belief_estimate, str) or belief_estimate not in BELIEF_ESTIMATES:
            raise ModelError(f"belief_estimate must be one of {', '.join(BELIEF_ESTIMATES)}, got {belief_estimate!r}")
        check_initial_radius(r0, cell if grid is None else max(grid.spacing[:2]))
        self.human, self.delta, self.gamma = human, float(delta), float(gamma)
        self.K = int(human.n_lambda)
        self.grid, self.cell, self.pad = grid, float(cell), float(pad)
        self.belief_cells, self.r0 = int(belief_cells), float(r0)
        self.belief_halfwidth = float(belief_halfwidth)
        self.n_headings, self.intrinsic = int(n_headings), intrinsic
        belief_points = max(grid.shape[2:], default=self.belief_cells) if grid is not None else self.belief_cells
        self.settings = settings or Settings(scheme="weno5", integrator="rk2", mode="set", dissipation="local",
                                             box_margin=8, **default_band_settings(self.K - 1, belief_points))
        self.clip = bool(clip)
        self.belief_scale, self.margin = belief_scale, margin
        self.belief_margin, self.belief_lag_rate = belief_margin, belief_lag_rate
        self.belief_estimate = belief_estimate
        #: the belief allowance (m) of each set of the last prediction, shape (T,)
        self.last_belief_margins = None
        self.last_solution = None
        self.last_timing = {}
        self._system_cache = {}

    def grid_for(self, position, horizon: float) -> Grid:
        """The (x, y, belief...) grid used for a prediction.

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
            When `position` lies outside the fixed grid.
        """
        if self.grid is not None:
            if not self.grid.contains_point(position, dims=(0, 1)):
                raise GridError(f"position {tuple(position)} is outside the predictor's grid "
                                f"x in [{self.grid.lo[0]}, {self.grid.hi[0]}], y in [{self.grid.lo[1]}, {self.grid.hi[1]}]")
            return self.grid
        hw = self.r0 + float(self.human.speed) * horizon + window_pad(self.pad, self.cell)
        xs = window_axis(position[0], hw, self.cell)
        ys = window_axis(position[1], hw, self.cell)
        nb = self.belief_cells
        return Grid((xs[0], ys[0]) + (0.0,) * (self.K - 1), (xs[1], ys[1]) + (1.0,) * (self.K - 1),
                    (xs[2], ys[2]) + (nb,) * (self.K - 1))

    def system_for(self, grid: Grid) -> BAFRSSystem:
        """The BA-FRS system on a grid (cached for the last few grids).

        Parameters
        ----------
        grid : Grid
            A grid from `grid_for`.

        Returns
        -------
        BAFRSSystem
            The joint dynamics with this predictor's model, δ, γ, headings and intrinsic change.
        """
        key = (grid.lo, grid.hi, grid.shape)
        sys_ = self._system_cache.get(key)
        if sys_ is None:
            sys_ = BAFRSSystem(self.human, grid, self.delta, self.gamma, self.n_headings, self.intrinsic)
            if len(self._system_cache) > 8:
                self._system_cache.clear()
            self._system_cache[key] = sys_
        return sys_

    def solve(self, position, belief, times, outputs: str = "full"):
        """The joint-space solution over (x, y, P_1..P_{K-1}).

        Parameters
        ----------
        position : array_like, shape (2,)
            Measured position (x, y), m.
        belief : array_like, shape (K,)
            Current belief (non-negative, summing to 1).
        times : array_like, shape (T,)
            Absolute prediction times, s, strictly increasing, T >= 2; times[0] is the time of the measurement.
        outputs : {"full", "projection"}
            What the solution keeps (`reach.solve`): the values, or only their (x, y) projection (`predict`).

        Returns
        -------
        Solution
            Values of shape (T, *grid.shape) on the relative times times - times[0]; also kept in
            `last_solution` (and timings in `last_timing`).

        Raises
        ------
        ModelError
            When the position, belief or times are malformed.
        GridError
            When the position lies outside a fixed grid or the arrays would exceed the memory limit.
        """
        x = _check_position(position)
        b = validate_belief_vector(belief, self.K)
        t = _check_times(times)
        t0 = _time.perf_counter()
        horizon = t[-1] - t[0]
        if self.grid is None:  # the window's size, checked before it is built
            n_xy = (2 * (self.r0 + float(self.human.speed) * horizon + window_pad(self.pad, self.cell)) / self.cell
                    + 3) ** 2
            check_memory(8.0 * n_xy * self.belief_cells ** (self.K - 1),
                         f"the window of a {horizon:g} s BA-FRS prediction (one float64 array)")
        grid = self.grid_for(x, horizon)
        # the solver's arrays, and the per-(x, y) heading likelihood tables (float64 and float32, twice each)
        check_memory(solve_bytes(grid, len(t)) + 24.0 * grid.shape[0] * grid.shape[1] * self.K * self.n_headings,
                     f"a BA-FRS prediction over {horizon:g} s on {grid}")
        system = self.system_for(grid)
        t1 = _time.perf_counter()
        sol = solve(system, grid, self.initial_values(grid, x, b), t - t[0], self.settings, outputs=outputs)
        t2 = _time.perf_counter()
        self.last_timing = {"setup": t1 - t0, "solve": t2 - t1, **{k: v for k, v in sol.stats.items()}}
        self.last_solution = sol
        return sol

    def predict(self, position, belief, times) -> Occupancy:
        """Where the person can be at each time under δ-likely headings.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position (x, y) measured at times[0], m.
        belief : array_like, shape (K,)
            Current belief over the K hypotheses (non-negative, summing to 1).
        times : array_like, shape (T,)
            Absolute times, s, strictly increasing, T >= 2; times[0] is the time of the measurement.

        Returns
        -------
        Occupancy
            One (x, y) polygon set (m) per time, never empty, containing the disk of radius r0 at times[0].

        Raises
        ------
        ModelError
            When the position, belief or times are malformed.
        GridError
            When the position lies outside a fixed grid or the arrays would exceed the memory limit.
        TruncatedPredictionError
            With ``on_edge="raise"``, when a set reaches the edge of the grid.

        Warns
        -----
        ReachWarning
            When the BA-FRS is empty at some time, or has vanished or lost a part numerically, and the full FRS
            disk is used there.
        """
        sol = self.solve(position, belief, times, outputs="projection")  # last_solution.values: solved again
        t = _check_times(times)
        t2, c2 = _time.perf_counter(), _time.process_time()
        margin = xy_margin(sol.grid, self.settings.mode, self.xy_margin) if self.margin is None else self.margin
        x, b = _check_position(position), validate_belief_vector(belief, self.K)
        raw = Occupancy.from_values(sol.grid, t, sol.projection(), dims=(0, 1))
        c3 = _time.process_time()
        # only the halved estimate compares sets; the bound needs none (saves the intersections)
        clipped = (None if self.belief_estimate == "bound"
                   else clip_to_reach(raw, x, self.r0, float(self.human.speed)).sets)
        extra = self.belief_margins(sol.grid, t, clipped, x, b)
        self.last_timing["cpu_belief_estimate"] = _time.process_time() - c3
        self.last_belief_margins = extra
        if self.margin is None and margin < default_margin(sol.grid, (0, 1), self.settings.mode):
            # one buffer per time: the larger of the cell margin and the shared margin + the belief allowance
            total = margin + belief_buffers(sol.grid, self.settings.mode, self.xy_margin, extra)
            occ = raw.replace_sets([grown_simplified(g, float(d), 0.0) for g, d in zip(raw.sets, total)])
        else:
            occ = raw.replace_sets([grown_simplified(g, margin, 0.0) for g in raw.sets]) if margin > 0 else raw
            if np.any(extra > 0):  # the belief resolution's allowance, growing with the time since the measurement
                occ = occ.replace_sets([grown(g, float(e)) for g, e in zip(occ.sets, extra)])
        # the joint solution's (x, y) projection reaching the grid's edge (the belief axes' ends are no edge)
        edge = Occupancy.first_edge_time(sol.grid, t, sol.projection(), dims=(0, 1))
        # from the time the solver's set {V <= 0} vanished (`reach.Solution.stats` "empty_from"), a set that grows
        # back (a part of it thinner than a cell, kept by the active box) lacks the parts that did not: none is used
        # and from the first time a part of the (x, y) set has no successor (`reach.lost_parts`)
        vanished = sol.stats.get("empty_from")
        lost = first_lost_part(sol.projection(), t, sol.grid.spacing[:2], float(self.human.speed))
        empty = [k for k in range(1, len(t)) if occ.sets[k].is_empty or (lost is not None and k >= lost)
                 or (vanished is not None and t[k] - t[0] >= vanished)]
        if empty:
            # no state of the BA-FRS survives (e.g. no heading is δ-likely there, or the set vanished numerically):
            # the person is still somewhere, so those times fall back to the full FRS disk r0 + v (t - t0) plus the
            # margin (never an empty answer)
            x = np.asarray(position, dtype=float)
            sets = list(occ.sets)
            for k in empty:
                sets[k] = circumscribed_disk(x, self.r0 + float(self.human.speed) * (t[k] - t[0]) + margin)
            occ = Occupancy(t, sets)
            why = "" if vanished is None and lost is None else ", or a part of it vanished numerically"
            warnings.warn(f"BA-FRS empty at {len(empty)} of {len(t) - 1} prediction times (no δ-likely heading, "
                          f"δ = {self.delta}{why}); the full FRS is used there", ReachWarning, stacklevel=2)
        if self.clip:  # the exact full FRS: removes nothing reachable
            occ = clip_to_reach(occ, _check_position(position), self.r0, float(self.human.speed))
        self.last_timing["contour"] = _time.perf_counter() - t2
        self.last_timing["cpu_contour"] = _time.process_time() - c2
        self.last_timing["empty_times_replaced"] = len(empty)
        return apply_edge_policy(occ, edge, sol.grid, self.on_edge, repr(self))

    def __repr__(self):
        return f"BAFRSPredictor({self.human!r}, delta={self.delta}, gamma={self.gamma})"
