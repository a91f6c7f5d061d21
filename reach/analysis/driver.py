"""`analyze_belief_times`: t_min and t_max of the belief, by the closed form or by HJ."""
from __future__ import annotations

import math
import time as _time
from dataclasses import replace

import numpy as np

from ..bafrs_window import window_axis
from ..errors import GridError, ModelError
from ..grid import Grid
from ..solver import Settings
from .closed_form import (
    DEFAULT_HORIZON_BELIEF,
    DEFAULT_HORIZON_JOINT,
    _check_common,
    belief_time_closed_form,
    position_independent,
)
from .paths import _belief_path_1d, _belief_path_joint, _field_gradient
from .results import BeliefTimes
from .systems import BeliefSystem, JointBeliefSystem
from .tube import _tube


def _default_settings(settings):
    """The solver settings of the analysis: the caller's scheme, integrator, cfl and dissipation, with mode "tube",
    direction "backward" and no active box.

    The solver's active box keeps cells far from the front at their initial values and lets them in at those
    stale values as the front approaches. That keeps the sign of V right (all an occupancy needs) but not its size
    near the front, and the analysis interpolates crossing times from those values: measured on the paper's
    example, WENO5 t_max came out 0.4 % late on an 801-cell belief grid with the box (0.0001 % without), and a
    first-order scheme with global dissipation stalled (t_min 14 % late at 641 cells, getting worse with
    refinement).
    """
    base = settings if settings is not None else Settings(scheme="weno5", integrator="rk3", cfl=0.75,
                                                         dissipation="local")
    if not isinstance(base, Settings):
        raise ModelError(f"settings must be a reach.Settings, got {type(base).__name__}")
    return replace(base, mode="tube", direction="backward", active_box=False)


def _check_q_axis(grid, axis, q0, target):
    lo, hi = grid.lo[axis], grid.hi[axis]
    if grid.periodic[axis] or lo < 0.0 - 1e-12 or hi > 1.0 + 1e-12:
        raise GridError(f"the belief axis must be a non-periodic part of [0, 1], got [{lo}, {hi}]")
    if not lo <= q0 or not target <= hi:
        raise GridError(f"the belief axis [{lo}, {hi}] must cover the prior P(λ*) = {q0:g} and the target {target:g}")


def analyze_belief_times(human, prior, true_lambda, delta: float, target: float, gamma: float = 1.0,
                         grid: Grid | None = None, horizon: float | None = None, position=(0.0, 0.0),
                         method: str = "auto", belief_cells: int | None = None, cell: float = 0.2,
                         pad: float = 0.5, output_dt: float | None = None, settings: Settings | None = None,
                         n_headings: int = 24, path_dt: float | None = None, n_snapshots: int = 8,
                         monotone: bool = True) -> BeliefTimes:
    """How soon (t_min) and how late at most (t_max) the belief P(λ*) reaches `target`, with the sequences.

    Parameters
    ----------
    human : HumanModel
        A two-hypothesis `reach` model.
    prior : array_like, shape (2,)
        (P(λ=0), P(λ=1)) at the start.
    true_lambda : int or str
        Index or label of the hypothesised truth λ*.
    delta : float
        Density threshold, 1/rad: the person shows only headings with P(u | x; λ*) >= δ.
    target : float
        The belief P(λ*) to reach, in (0, 1).
    gamma : float
        Observation rate, 1/s.
    grid : Grid, optional
        A 1-D grid over q (method "belief") or an (x, y, q) grid. Default: q in [0, 1] with `belief_cells`
        points and, for "joint", an (x, y) window of spacing `cell` and half-width speed * horizon + `pad`
        around `position`.
    horizon : float, optional
        How long to look, s (default 30 s for "belief", 6 s for "joint"); a time not reached by then is inf,
        with the reason.
    position : array_like, shape (2,)
        Start of the person, m; used by "joint" only.
    method : {"auto", "belief", "joint"}
        "belief" (1-D in q = P(λ*), for a position-independent policy), "joint" ((x, y, q), the person
        starting at `position`), or "auto" (belief when the policy does not depend on the position).
    belief_cells : int, optional
        Points of the default q axis (201 for "belief", 51 for "joint").
    cell : float
        Spacing of the default (x, y) window, m.
    pad : float
        Extra half-width of the default window, m.
    output_dt : float, optional
        Spacing of the output times whose crossings are interpolated, s (default 0.02 / 0.05 s).
    settings : Settings, optional
        Solver settings (scheme, integrator, cfl, dissipation; mode, direction and active box are set here:
        "tube", "backward", off).
    n_headings : int
        Allowed heading samples per cell ("joint").
    path_dt : float, optional
        Step of the sequences, s (default 0.01 / 0.05 s; the heading is held over a step, the belief
        integrated in log-odds, the hit time inside the last step in closed form).
    n_snapshots : int
        Stored value slices of a joint computation (1-D stores every output time).
    monotone : bool
        In the 1-D problem, bound the dissipation by the rate the value's monotonicity in q makes active (see
        `BeliefSystem`; False gives the plain bound max(|f_fast|, |f_slow|), stiff for t_max).

    Returns
    -------
    BeliefTimes
        t_min and t_max (s), the sequences realising them, the value data and, for a position-independent
        policy, the closed form (the HJ formulation: see the module docstring and the guide page "Prediction
        analysis").

    Raises
    ------
    ModelError
        When an argument is invalid, or method "belief" is asked for a position-dependent policy.
    GridError
        When the grid does not cover the prior and the target.
    """
    K, lam, b, q0, target, delta, gamma = _check_common(human, prior, true_lambda, delta, target, gamma)
    if method not in ("auto", "belief", "joint"):
        raise ModelError(f"method must be 'auto', 'belief' or 'joint', got {method!r}")
    indep = position_independent(human)
    if method == "auto":
        method = "belief" if indep else "joint"
    if method == "belief" and not indep:
        raise ModelError(f"{human!r} depends on the position: the 1-D belief reduction does not apply; "
                         f"use method='joint'")
    if horizon is None:
        horizon = DEFAULT_HORIZON_BELIEF if method == "belief" else DEFAULT_HORIZON_JOINT
    if np.ndim(horizon) != 0 or not np.isfinite(horizon) or horizon <= 0:
        raise ModelError(f"horizon must be a positive number of seconds, got {horizon!r}")
    horizon = float(horizon)
    x0 = np.asarray(position, dtype=float).reshape(-1)
    if x0.shape != (2,) or not np.all(np.isfinite(x0)):
        raise ModelError(f"position must be two finite coordinates (m), got {position!r}")
    settings = _default_settings(settings)
    label = human.labels[lam] if len(human.labels) > lam else str(lam)
    wall0 = _time.perf_counter()
    closed = belief_time_closed_form(human, b, lam, delta, target, gamma) if indep else None
    stats = {}

    if method == "belief":
        if grid is None:
            n = 201 if belief_cells is None else int(belief_cells)
            grid = Grid((0.0,), (1.0,), (n,))
        if not isinstance(grid, Grid) or grid.ndim != 1:
            raise GridError(f"method 'belief' needs a 1-D grid over P(λ*), got {grid!r}")
        _check_q_axis(grid, 0, q0, target)
        fast = (closed.heading_fast, *_lik_pair(human, lam, closed.heading_fast))
        slow = (closed.heading_slow, *_lik_pair(human, lam, closed.heading_slow))
        odt = 0.02 if output_dt is None else float(output_dt)
        pdt = 0.01 if path_dt is None else float(path_dt)
        l0 = target - grid.axes[0]
        z0 = (q0,)
        t1 = _time.perf_counter()
        values, hits = [], []
        for control in ("max", "min"):
            sys_ = BeliefSystem(fast[1:], slow[1:], gamma, control, monotone=monotone)
            hv, hit = _tube(sys_, grid, l0, z0, horizon, odt, settings, True, 0, 0.05)
            if monotone and control == "min" and sys_.negative_costate < -1e-3:
                # the value lost its monotonicity (it should not): redo with the full dissipation bound
                stats.setdefault("monotone_fallback", []).append((control, sys_.negative_costate))
                sys_ = BeliefSystem(fast[1:], slow[1:], gamma, control, monotone=False)
                hv, hit = _tube(sys_, grid, l0, z0, horizon, odt, settings, True, 0, 0.05)
            hv.stats["negative_costate"] = sys_.negative_costate
            values.append(hv)
            hits.append(hit)
        stats["solve_s"] = _time.perf_counter() - t1
        t1 = _time.perf_counter()
        paths = []
        for kind, hv, hit in zip(("fastest", "slowest"), values, hits):
            grad = _field_gradient(grid, hv.arrival, hv.final)
            t_end = 2.0 * hit + 1.0 if hit is not None else horizon
            paths.append(_belief_path_1d(kind, grad, grid, q0, target, fast, slow, gamma, lam, t_end, pdt))
        stats["paths_s"] = _time.perf_counter() - t1
    else:
        if grid is None:
            nq = 51 if belief_cells is None else int(belief_cells)
            hw = float(human.speed) * horizon + pad
            xs = window_axis(x0[0], hw, cell)
            ys = window_axis(x0[1], hw, cell)
            grid = Grid((xs[0], ys[0], 0.0), (xs[1], ys[1], 1.0), (xs[2], ys[2], nq))
        if not isinstance(grid, Grid) or grid.ndim != 3:
            raise GridError(f"method 'joint' needs an (x, y, P(λ*)) grid, got {grid!r}")
        _check_q_axis(grid, 2, q0, target)
        if not grid.contains_point(x0, dims=(0, 1)):
            raise GridError(f"position {tuple(x0)} is outside the grid's (x, y) box")
        odt = 0.05 if output_dt is None else float(output_dt)
        pdt = 0.05 if path_dt is None else float(path_dt)
        t1 = _time.perf_counter()
        sys_max = JointBeliefSystem(human, lam, grid, delta, gamma, "max", n_headings)
        stats["setup_s"] = _time.perf_counter() - t1
        l0 = np.broadcast_to(target - grid.axes[2][None, None, :], grid.shape).copy()
        z0 = (x0[0], x0[1], q0)
        t1 = _time.perf_counter()
        values, hits = [], []
        for control in ("max", "min"):
            sys_ = sys_max if control == "max" else sys_max.with_control("min")
            hv, hit = _tube(sys_, grid, l0, z0, horizon, odt, settings, False, n_snapshots, 0.1)
            values.append(hv)
            hits.append(hit)
        stats["solve_s"] = _time.perf_counter() - t1
        t1 = _time.perf_counter()
        paths = []
        for kind, hv, hit in zip(("fastest", "slowest"), values, hits):
            grad = _field_gradient(grid, hv.arrival, hv.final)
            t_end = min(1.5 * hit + 0.5, horizon) if hit is not None else horizon
            paths.append(_belief_path_joint(kind, grad, grid, human, lam, x0, q0, target, delta, gamma, t_end, pdt,
                                            n_headings))
        stats["paths_s"] = _time.perf_counter() - t1
    t_min = hits[0] if hits[0] is not None else math.inf
    t_max = hits[1] if hits[1] is not None else math.inf
    reason_min = reason_max = None
    if not np.isfinite(t_min):
        reason_min = closed.reason_min if closed is not None and closed.reason_min else (
            f"no δ-likely observation sequence brings P(λ*) to {target:g} within the horizon of {horizon:g} s "
            f"(the fastest sequence found reaches {paths[0].q[-1]:.4g})")
    if not np.isfinite(t_max):
        reason_max = closed.reason_max if closed is not None and closed.reason_max else (
            f"within the horizon of {horizon:g} s some δ-likely observation sequence keeps P(λ*) below {target:g} "
            f"(the slowest sequence found has P(λ*) = {paths[1].q[-1]:.4g} at {paths[1].times[-1]:.3g} s)")
    stats["wall_s"] = _time.perf_counter() - wall0
    stats["steps"] = [v.stats["steps"] for v in values]
    return BeliefTimes(t_min=float(t_min), t_max=float(t_max), reason_min=reason_min, reason_max=reason_max,
                       fastest=paths[0], slowest=paths[1], values_fast=values[0], values_slow=values[1],
                       closed_form=closed, method=method, true_lambda=lam, label=label, prior=b, target=target,
                       delta=delta, gamma=gamma, horizon=horizon, position=x0, grid=grid, stats=stats)


def _lik_pair(human, lam, u):
    L = np.asarray(human.likelihood(np.array([u]), np.zeros((1, 2))), dtype=float)[0, 0]
    return float(L[lam]), float(L[1 - lam])
