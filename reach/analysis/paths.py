"""The extremal observation sequences (fastest and slowest) integrated from the arrival-time fields."""
from __future__ import annotations

import math

import numpy as np

from ..controls import allowed_arcs_many
from ..angles import wrap_angle
from .closed_form import _flow_rate, _ratio, belief_travel_time
from .results import BeliefPath
from .systems import headings_for
from .tube import _interp_point


def _field_gradient(grid, arrival, final):
    """Gradients (2, ndim, *shape): of the arrival-time field (nan next to states not reached in the computed time)
    and of the final values W (defined everywhere; the same sign structure, used where the first is nan)."""
    a = np.where(np.isfinite(arrival), arrival, np.nan)
    if grid.ndim > 1:
        ga, gf = np.array(np.gradient(a, *grid.spacing)), np.array(np.gradient(final, *grid.spacing))
    else:
        ga, gf = np.gradient(a, grid.spacing[0])[None], np.gradient(final, grid.spacing[0])[None]
    return np.stack([ga, gf])


def _costate(grid, grad, point):
    """The interpolated gradient of the arrival field at a point, or of W where the former is undefined there."""
    for field in grad:
        g = np.array([_interp_point(grid, field[d], point) for d in range(grid.ndim)])
        if np.all(np.isfinite(g)) and np.any(g != 0):
            return g
    return None


def _step_belief(q, ls, lo, gamma, h):
    """q after h seconds of q' = gamma q (1 - q) (ls - lo) / (q ls + (1 - q) lo), likelihoods held: RK4 in the
    log-odds s (where ds/dt = gamma (ls - lo) / (q ls + (1 - q) lo) is smooth and bounded), with sub-steps that
    keep each change of s below 0.05."""
    if h <= 0 or ls == lo or q <= 0.0 or q >= 1.0:
        return q
    s = math.log(q / (1.0 - q))

    def rate(s_):
        qq = 1.0 / (1.0 + math.exp(-s_)) if s_ > -700 else 0.0
        den = qq * ls + (1.0 - qq) * lo
        return gamma * (ls - lo) / den if den > 0 else 0.0

    r0 = abs(rate(s))
    n = max(1, int(math.ceil(h * max(r0, gamma * abs(ls - lo) / max(ls, lo)) / 0.05)))
    n = min(n, 10000)
    dt = h / n
    for _ in range(n):
        k1 = rate(s)
        k2 = rate(s + 0.5 * dt * k1)
        k3 = rate(s + 0.5 * dt * k2)
        k4 = rate(s + dt * k3)
        s += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    if s > 700:
        return 1.0
    return 1.0 / (1.0 + math.exp(-s))


def _finish_path(kind, times, heads, q, xs, lam, n_used, reached):
    """Cut the arrays to the samples used (the last one at the hit time when the target was reached)."""
    times, heads, q = times[:n_used].copy(), heads[:n_used].copy(), q[:n_used].copy()
    if n_used >= 2:
        heads[-1] = heads[-2]
    beliefs = np.zeros((n_used, 2))
    beliefs[:, lam] = q
    beliefs[:, 1 - lam] = 1 - q
    return BeliefPath(kind=kind, times=times, headings=heads, beliefs=beliefs, q=q,
                      positions=None if xs is None else xs[:n_used].copy(), reached_at=reached)


def _hit_in_step(t, h, q_start, ls, lo, target, gamma):
    """Time within a held-heading step at which q reaches the target (closed form for the held ratio)."""
    tau = belief_travel_time(_ratio(ls, lo), q_start, target, gamma) if q_start < target else 0.0
    return t + min(max(tau, 0.0), h)


def _belief_path_1d(kind, grad, grid, q0, target, fast, slow, gamma, lam, t_end, dt):
    """Integrate the belief from q0 (until it reaches the target or t_end) with the extremal heading picked at
    each step from the costate: argmin_u grad T . f for the fastest, argmax for the slowest."""
    (uf, lsf, lof), (us, lss, los) = fast, slow
    n = max(2, int(math.ceil(t_end / dt)) + 1)
    times = np.linspace(0.0, t_end, n)
    q = np.empty(n)
    heads = np.empty(n)
    q[0] = q0
    for i in range(n - 1):
        g = _costate(grid, grad, (q[i],))
        gi = math.nan if g is None else float(g[0])
        ff = float(_flow_rate(q[i], lsf, lof, gamma))
        fs = float(_flow_rate(q[i], lss, los, gamma))
        if not np.isfinite(gi) or gi == 0:
            pick_fast = kind == "fastest"
        else:
            pick_fast = (gi * ff <= gi * fs) if kind == "fastest" else (gi * ff > gi * fs)
        u, ls, lo = (uf, lsf, lof) if pick_fast else (us, lss, los)
        heads[i] = u
        h = times[i + 1] - times[i]
        q[i + 1] = _step_belief(q[i], ls, lo, gamma, h)
        if q[i + 1] >= target:
            times[i + 1] = _hit_in_step(times[i], h, q[i], ls, lo, target, gamma)
            q[i + 1] = target
            return _finish_path(kind, times, heads, q, None, lam, i + 2, float(times[i + 1]))
    return _finish_path(kind, times, heads, q, None, lam, n, math.inf)


def _belief_path_joint(kind, grad, grid, human, lam, x0, q0, target, delta, gamma, t_end, dt, n_headings):
    """Integrate (x, q) from z0 (until the target or t_end) with the extremal heading of grad T . f over the
    allowed arcs, found exactly at the step's midpoint (predictor-corrector: a heading riding an arc edge stays
    allowed along the step to second order instead of lagging behind the edge as the person moves); the heading
    is held over the step, the belief integrated with the likelihoods at the midpoint, the hit time in closed form.
    """
    n = max(2, int(math.ceil(t_end / dt)) + 1)
    times = np.linspace(0.0, t_end, n)
    xs = np.empty((n, 2))
    q = np.empty(n)
    heads = np.full(n, np.nan)
    xs[0], q[0] = x0, q0
    v = float(human.speed)
    other = 1 - lam
    n_cand = max(n_headings, 64)

    def select(x, qq):
        cand = headings_for(human, lam, x, delta, n_cand)[0]
        cand = cand[np.isfinite(cand)]
        if len(cand) == 0:  # no δ-likely heading here (not for a unimodal model with δ below its peak)
            return None
        L = np.asarray(human.likelihood_at(cand, np.broadcast_to(x, (len(cand), 2))), dtype=float)
        fq = _flow_rate(qq, L[:, lam], L[:, other], gamma)
        g = _costate(grid, grad, (x[0], x[1], qq))
        if g is None:  # no information: the belief's own direction (time to go falls as q rises)
            g = np.array([0.0, 0.0, -1.0])
        score = g[0] * v * np.cos(cand) + g[1] * v * np.sin(cand) + g[2] * fq
        return float(cand[int(np.argmin(score)) if kind == "fastest" else int(np.argmax(score))])

    def lik(u, x):
        L = np.asarray(human.likelihood_at(np.array([u]), np.asarray(x, dtype=float)[None]), dtype=float)[0]
        return float(L[lam]), float(L[other])

    for i in range(n - 1):
        h = times[i + 1] - times[i]
        u0 = select(xs[i], q[i])
        if u0 is None:
            xs[i + 1], q[i + 1] = xs[i], q[i]
            continue
        mid = xs[i] + 0.5 * v * h * np.array([math.cos(u0), math.sin(u0)])
        q_mid = _step_belief(q[i], *lik(u0, xs[i]), gamma, 0.5 * h)
        u = select(mid, q_mid)
        if u is None:
            u = u0
        elif abs(wrap_angle(u - u0)) > 1e-9:
            # the corrector turned: the midpoint moved, so keep u inside the allowed set at the actual midpoint
            onehot = np.eye(2)[lam]
            arcs = allowed_arcs_many(human, onehot, (xs[i] + 0.5 * v * h * np.array([math.cos(u), math.sin(u)]))[None],
                                     delta, n_samples=180)
            uu = float(arcs.project(np.array([u]))[0])
            u = uu if np.isfinite(uu) else u
        heads[i] = u
        e = np.array([math.cos(u), math.sin(u)])
        ls, lo = lik(u, xs[i] + 0.5 * v * h * e)
        q[i + 1] = _step_belief(q[i], ls, lo, gamma, h)
        xs[i + 1] = xs[i] + v * h * e
        if q[i + 1] >= target:
            t_hit = _hit_in_step(times[i], h, q[i], ls, lo, target, gamma)
            times[i + 1], q[i + 1] = t_hit, target
            xs[i + 1] = xs[i] + v * (t_hit - times[i]) * e
            return _finish_path(kind, times, heads, q, xs, lam, i + 2, float(t_hit))
    return _finish_path(kind, times, heads, q, xs, lam, n, math.inf)
