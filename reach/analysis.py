"""Prediction analysis (paper section V): how soon, and how late at most, the belief becomes right.

Two hypotheses λ* (the hypothesised truth) and λ' (the other), the belief coordinate q = P(λ*), the prior q0.
While the person shows headings u that are at least δ-likely under λ*, U(x) = {u : P(u | x; λ*) >= δ}, the
belief moves as (DESIGN.md section 4, k = 0)

    q' = gamma q (1 - q) (r - 1) / (1 + (r - 1) q),   r(x, u) = P(u | x; λ*) / P(u | x; λ'),

and the person as x' = v (cos u, sin u). The questions: t_min, the earliest time at which the belief can reach
q >= target (the most informative δ-likely observations), and t_max, the time by which it has reached the target
whatever δ-likely observations are shown (the least informative ones); both with the observation sequences.

HJ formulation (backward, an equivalent of the paper's forward sets). With the target set {q >= target} as
the initial set of a backward reachable tube, l(z) = target - q:
- "some control" (Hamiltonian max over U): z0 lies in the tube at τ exactly when some δ-likely sequence
  from z0 reaches the target by τ, i.e. when the forward reachable set of z0 touches the target by τ.
  t_min = the first τ with W_max(τ, z0) <= 0.
- "every control" (min over U): z0 lies in the tube at τ when every δ-likely sequence from z0 has reached the
  target by τ, i.e. when the forward set of states reachable without having reached the target is empty.
  t_max = the first τ with W_min(τ, z0) <= 0 (inf if that never happens within the horizon).
The crossing times are interpolated between output times, at every cell: the arrival-time fields T_min(z),
T_max(z) (the minimum and the maximum time to the target from every state) are part of the result, and the
extremal observation sequences follow from them: u = argmin_u grad T_min . f for the fastest, argmax_u
grad T_max . f for the slowest, held over short steps and integrated forward from z0 (the belief in log-odds;
each sequence's own hitting time, `BeliefPath.reached_at`, is an independent check of the HJ numbers).

Structure: when the policy does not depend on the position, f_q depends on u only through r, and f_q grows
with r at every q, so the extremal headings are the allowed headings of largest and smallest r, the same at
every instant: the problem is 1-D in q (`method="belief"`) and has the closed form of
`belief_time_closed_form`. Otherwise (goal-directed people) it is solved over (x, y, q) (`method="joint"`).
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit, prange
from scipy.optimize import minimize_scalar

from .bafrs import window_axis
from .beliefs import observation_flow, validate_belief
from .controls import allowed_arcs, allowed_arcs_many
from .errors import GridError, ModelError
from .grid import Grid
from .models import TWO_PI, GoalDirectedHuman, HumanModel, RationalIrrationalHuman, as_positions, wrap_angle
from .solver import Settings, solve
from .systems import System

__all__ = ["analyze_belief_times", "belief_time_closed_form", "belief_travel_time", "BeliefTimes",
           "ClosedFormTimes", "BeliefPath", "HJValues", "position_independent", "BeliefSystem",
           "JointBeliefSystem"]

#: Default horizons (s): the 1-D belief problem is cheap; the joint one sizes its (x, y) window by it.
DEFAULT_HORIZON_BELIEF = 30.0
DEFAULT_HORIZON_JOINT = 6.0
#: Likelihood ratios within this of 1 count as 1 (the belief does not move).
RATIO_TOL = 1e-8


# ---------------------------------------------------------------------------------------------------------------
# the closed form
# ---------------------------------------------------------------------------------------------------------------

def _logit(p):
    return math.log(p / (1.0 - p))


def belief_travel_time(ratio: float, p0: float, p1: float, gamma: float = 1.0) -> float:
    """Time (s) for q = P(λ*) to go from p0 to p1 > p0 under a constant likelihood ratio r = P(u|λ*) / P(u|λ').

    Integrates q' = gamma q (1 - q) (r - 1) / (1 + (r - 1) q):
    T = (1 / gamma) [(logit p1 - logit p0) / (r - 1) + ln((1 - p0) / (1 - p1))]; inf when r <= 1 (the belief
    stays put or moves away; r within RATIO_TOL = 1e-8 of 1 counts as 1, since an arc edge found by root finding
    carries that much rounding); r = inf (an observation impossible under λ') gives (1 / gamma) ln((1 - p0) / (1 - p1)).
    """
    r, p0, p1, gamma = float(ratio), float(p0), float(p1), float(gamma)
    if not (0.0 < p0 < 1.0 and 0.0 < p1 < 1.0) or p1 < p0:
        raise ModelError(f"belief_travel_time needs 0 < p0 <= p1 < 1, got p0={p0}, p1={p1}")
    if not (np.isfinite(gamma) and gamma > 0):
        raise ModelError(f"gamma must be a positive observation rate (1/s), got {gamma}")
    if math.isnan(r) or r < 0:
        raise ModelError(f"the likelihood ratio must be non-negative, got {r}")
    if p1 == p0:
        return 0.0
    if r <= 1.0 + RATIO_TOL:
        return math.inf
    first = 0.0 if math.isinf(r) else (_logit(p1) - _logit(p0)) / (r - 1.0)
    return (first + math.log((1.0 - p0) / (1.0 - p1))) / gamma


def _flow_rate(q, ls, lo, gamma):
    """q' for likelihoods ls = P(u|λ*), lo = P(u|λ') (arrays broadcast), written without the ratio."""
    den = q * ls + (1.0 - q) * lo
    with np.errstate(divide="ignore", invalid="ignore"):
        out = gamma * q * (1.0 - q) * (ls - lo) / den
    return np.where(den > 0, out, 0.0)


def position_independent(human, n_positions: int = 6, n_headings: int = 64) -> bool:
    """Whether P(u | x; λ) does not depend on x (checked on a few positions; exact for the library's models)."""
    if isinstance(human, RationalIrrationalHuman):
        return human.goal is None
    if isinstance(human, GoalDirectedHuman):
        return False
    rng = np.random.default_rng(0)
    pos = rng.uniform(-5.0, 5.0, (n_positions, 2))
    u = -math.pi + TWO_PI * np.arange(n_headings) / n_headings
    L = np.asarray(human.likelihood(u, pos), dtype=float)
    return bool(np.allclose(L, L[:1], rtol=1e-9, atol=1e-12))


@dataclass(frozen=True)
class ClosedFormTimes:
    """The closed-form answer for a position-independent policy (`belief_time_closed_form`).

    t_min / t_max (s, inf when never); heading_fast / heading_slow (rad): the most / least informative allowed
    headings (constant over time); ratio_fast / ratio_slow: their likelihood ratios P(u|λ*) / P(u|λ');
    arcs: the allowed headings {u : P(u|λ*) >= δ} as (start, end) arcs; reason_min / reason_max: why a time is
    infinite (None when finite).
    """

    t_min: float
    t_max: float
    heading_fast: float
    heading_slow: float
    ratio_fast: float
    ratio_slow: float
    arcs: tuple
    prior: float
    target: float
    gamma: float
    delta: float
    reason_min: str | None = None
    reason_max: str | None = None

    def travel_time(self, p0: float, p1: float, kind: str = "fast") -> float:
        """Closed-form time from q = p0 to p1 under the fastest ("fast") or slowest ("slow") heading."""
        r = self.ratio_fast if kind == "fast" else self.ratio_slow
        return belief_travel_time(r, p0, p1, self.gamma)

    def belief_at(self, times, kind: str = "fast") -> np.ndarray:
        """q(t) = P(λ*) at the given times (s) under the constant fastest / slowest heading (exact flow)."""
        r = self.ratio_fast if kind == "fast" else self.ratio_slow
        t = np.asarray(times, dtype=float).reshape(-1)
        lik = np.array([1.0, 0.0]) if math.isinf(r) else np.array([r, 1.0])
        p = np.tile([self.prior, 1.0 - self.prior], (len(t), 1))
        return observation_flow(p, np.tile(lik, (len(t), 1)), self.gamma * t)[:, 0]


def _check_common(human, prior, true_lambda, delta, target, gamma):
    if not isinstance(human, HumanModel):
        raise ModelError(f"human must be a reach human model (e.g. RationalIrrationalHuman), got {human!r}")
    K = int(human.n_lambda)
    if K != 2:
        raise ModelError(f"the belief-time analysis compares two hypotheses (λ* against the other); "
                         f"this model has {K} (got {human!r})")
    labels = tuple(getattr(human, "labels", ()) or ())
    if isinstance(true_lambda, str):
        if true_lambda not in labels:
            raise ModelError(f"unknown λ* {true_lambda!r}: choose an index in 0..{K - 1} or one of {list(labels)}")
        lam = labels.index(true_lambda)
    elif isinstance(true_lambda, (bool, np.bool_)) or not isinstance(true_lambda, (int, np.integer)):
        raise ModelError(f"unknown λ* {true_lambda!r}: give an integer index in 0..{K - 1} or one of {list(labels)}")
    else:
        lam = int(true_lambda)
        if not 0 <= lam < K:
            raise ModelError(f"unknown λ* {true_lambda!r}: the model has hypotheses 0..{K - 1} {list(labels)}")
    b = validate_belief(prior, K, "prior")
    if b.ndim != 1:
        raise ModelError(f"prior must be one belief of {K} entries ordered by λ, got shape {b.shape}")
    if isinstance(target, (bool, np.bool_)) or np.ndim(target) != 0 or not np.isfinite(target) \
            or not 0.0 < float(target) < 1.0:
        raise ModelError(f"target must be a probability strictly between 0 and 1 (the belief P(λ*) to reach), "
                         f"got {target!r}")
    target = float(target)
    if np.ndim(delta) != 0 or not np.isfinite(delta) or delta < 0:
        raise ModelError(f"delta must be a finite, non-negative density threshold (1/rad), got {delta!r}")
    if np.ndim(gamma) != 0 or not np.isfinite(gamma) or gamma <= 0:
        raise ModelError(f"gamma must be a positive observation rate (1/s), got {gamma!r}")
    q0 = float(b[lam])
    name = labels[lam] if lam < len(labels) else str(lam)
    if q0 >= target:
        raise ModelError(f"the prior {b.tolist()} already gives P(λ*={lam}, {name}) = {q0:g} >= target {target:g}: "
                         f"nothing to reach")
    if q0 <= 0.0:
        raise ModelError(f"the prior {b.tolist()} gives λ*={lam} ({name}) probability 0: no observation can raise it")
    return K, lam, b, q0, target, float(delta), float(gamma)


def _arc_headings(arcset, n: int) -> np.ndarray:
    """n headings per cell spread over its allowed arcs, every arc end included: ArcSet (M rows) -> (M, n).

    A cell with one arc gets n equally spaced headings from start to end; several arcs share n in proportion to
    their lengths (at least their two ends each); a cell without arcs gets nan.
    """
    M = arcset.n_cells
    out = np.full((M, n), np.nan)
    counts = arcset.counts
    one = counts == 1
    if one.any():
        s = np.nanmin(arcset.starts[one], axis=1)
        e = np.nanmax(np.where(np.isfinite(arcset.starts[one]), arcset.ends[one], -np.inf), axis=1)
        w = np.linspace(0.0, 1.0, n)
        out[one] = s[:, None] + (e - s)[:, None] * w[None, :]
    for m in np.nonzero(counts > 1)[0]:
        arcs = [(s, e) for s, e in zip(arcset.starts[m], arcset.ends[m]) if np.isfinite(s)]
        lengths = np.array([e - s for s, e in arcs])
        k = np.maximum(2, np.floor(n * lengths / lengths.sum()).astype(int))
        while k.sum() > n and np.any(k > 2):
            k[np.argmax(k)] -= 1
        pts = np.concatenate([np.linspace(s, e, kk) for (s, e), kk in zip(arcs, k)])[:n]
        out[m, :len(pts)] = pts
        out[m, len(pts):] = pts[0]
    return out


def _no_allowed_heading(human, lam, delta, where=""):
    return ModelError(f"no heading is δ-likely under λ*={lam} ({human.labels[lam] if human.labels else lam}){where}: "
                      f"its density never reaches δ = {delta:g} 1/rad; lower δ")


def _extremal_headings(human, lam, delta, position, n_samples):
    """Allowed arcs at `position` and the allowed headings of largest and smallest likelihood ratio.

    Returns (arcs, [(u, ls, lo) fast, (u, ls, lo) slow]); the ratio r = ls / lo is compared without dividing
    (lo may vanish). Sampled on the arcs (ends included), then refined by a bounded scalar search.
    """
    other = 1 - lam
    pos = np.asarray(position, dtype=float).reshape(1, 2)

    def lik(u):
        u = np.asarray(u, dtype=float).reshape(-1)
        return np.asarray(human.likelihood(u, pos), dtype=float)[0]

    arcs = allowed_arcs(lambda u: lik(u)[:, lam], delta, n_samples=n_samples)
    if not arcs:
        raise _no_allowed_heading(human, lam, delta)
    us = np.concatenate([np.linspace(s, e, 2001) for s, e in arcs])
    L = lik(us)
    ls, lo = L[:, lam], L[:, other]
    with np.errstate(divide="ignore", invalid="ignore"):
        log_r = np.log(ls) - np.log(lo)
    out = []
    for sign in (1.0, -1.0):
        j = int(np.argmax(sign * log_r))
        u_best = us[j]
        if np.isfinite(log_r[j]) and 0 < j < len(us) - 1 and abs(us[j + 1] - us[j - 1]) < 1.0:
            a, b = us[j - 1], us[j + 1]

            def neg(u):
                ll = lik(u)[0]
                with np.errstate(divide="ignore"):
                    return -sign * (math.log(ll[lam]) - math.log(ll[other]))

            res = minimize_scalar(neg, bounds=(min(a, b), max(a, b)), method="bounded",
                                  options={"xatol": 1e-12})
            if res.success and -res.fun > sign * log_r[j]:
                u_best = float(res.x)
        ll = lik(u_best)[0]
        out.append((float(wrap_angle(u_best)), float(ll[lam]), float(ll[other])))
    return tuple(arcs), out


def _ratio(ls, lo):
    return math.inf if lo <= 0 else ls / lo


def _reason_fast(r, u):
    return (f"no δ-likely heading makes λ* more likely: the most informative allowed one, u = {u:.4g} rad, has "
            f"likelihood ratio r = P(u|λ*)/P(u|λ') = {r:.4g} <= 1, so the belief never rises")


def _reason_slow(r, u, ls, delta, lo):
    edge = abs(ls - delta) <= 1e-6 * max(delta, 1e-300)
    uniform = abs(lo - 1.0 / TWO_PI) <= 1e-12
    how = "leaves the belief unchanged" if abs(r - 1.0) <= RATIO_TOL else "moves the belief away from λ*"
    where = " (the edge of the allowed arc, where P(u|λ*) = δ)" if edge else ""
    ratio = f"r = 2 pi δ = {r:.4g}" if edge and uniform else f"r = P(u|λ*)/P(u|λ') = {r:.4g}"
    tail = f" (t_max is finite only for δ > 1/(2 pi) = {1 / TWO_PI:.4g})" if edge and uniform else ""
    return (f"the least informative allowed heading, u = {u:.4g} rad{where}, has likelihood ratio {ratio} <= 1: it "
            f"{how}, so a δ-likely observation sequence never reaches the target{tail}")


def belief_time_closed_form(human, prior, true_lambda, delta, target, gamma: float = 1.0,
                            n_samples: int = 720) -> ClosedFormTimes:
    """t_min and t_max in closed form for a policy that does not depend on the position.

    human: a two-hypothesis model whose P(u | λ) does not depend on x (e.g. `RationalIrrationalHuman` with a
    fixed nominal heading); prior ordered by λ; true_lambda: index or label of λ*; delta: density threshold
    (1/rad) defining the allowed headings {u : P(u|λ*) >= δ}; target: the belief P(λ*) to reach; gamma: the
    observation rate (1/s). With r(u) = P(u|λ*) / P(u|λ'), the belief q = P(λ*) moves as
    q' = gamma q (1 - q) (r - 1) / (1 + (r - 1) q), which grows with r at every q, so the fastest sequence holds
    the allowed heading of largest r and the slowest the one of smallest r, and
    T = (1/gamma) [(logit target - logit q0) / (r - 1) + ln((1 - q0) / (1 - target))] (`belief_travel_time`).
    For the rational/irrational model with λ* = rational: r is largest at u = u* and smallest at the arc edge
    |u - u*| = sqrt(-2 sigma^2 ln(sqrt(2 pi) sigma δ)), where r = 2 pi δ (t_max finite only for δ > 1/(2 pi)).
    """
    K, lam, b, q0, target, delta, gamma = _check_common(human, prior, true_lambda, delta, target, gamma)
    if not position_independent(human):
        raise ModelError(f"{human!r} depends on the position, so there is no closed form; use "
                         f"reach.analyze_belief_times (it solves the (x, y, belief) problem)")
    arcs, ((uf, lsf, lof), (us, lss, los)) = _extremal_headings(human, lam, delta, (0.0, 0.0), n_samples)
    rf, rs = _ratio(lsf, lof), _ratio(lss, los)
    t_min = belief_travel_time(rf, q0, target, gamma)
    t_max = belief_travel_time(rs, q0, target, gamma)
    return ClosedFormTimes(t_min=t_min, t_max=t_max, heading_fast=uf, heading_slow=us, ratio_fast=rf, ratio_slow=rs,
                           arcs=arcs, prior=q0, target=target, gamma=gamma, delta=delta,
                           reason_min=None if np.isfinite(t_min) else _reason_fast(rf, uf),
                           reason_max=None if np.isfinite(t_max) else _reason_slow(rs, us, lss, delta, los))


# ---------------------------------------------------------------------------------------------------------------
# the systems
# ---------------------------------------------------------------------------------------------------------------

class BeliefSystem(System):
    """q' = gamma q (1 - q) (r - 1) / (1 + (r - 1) q) on a 1-D grid over q = P(λ*), r in [r_slow, r_fast].

    Position-independent policies: f grows with r at every q, so max / min over the allowed headings is taken
    over the two extremal headings only, given by their likelihoods (ls, lo) = (P(u|λ*), P(u|λ')):
    H(q, p) = max (control "max") or min ("min") of p f(q, fast) and p f(q, slow).

    Dissipation: |dH/dp| is f(q, fast) or f(q, slow) depending on the sign of p. With `monotone=True` the bound
    is the rate the Hamiltonian uses for p >= 0 only (the fast rate for "max", the slow one for "min"): valid
    because the value functions of the analysis, W = target - q at τ = 0, stay non-increasing in q (1-D flows
    preserve order, so a larger belief reaches the target no later), hence p = -dW/dq >= 0 in the backward
    solve. This removes the stiff part of the t_max computation: the slow front no longer carries the
    dissipation (and the CFL step) of the fast rate (9 times the slow one at the paper's prior, 27 near q = 0).
    `negative_costate` records the most negative p seen (a check of the assumption).
    """

    def __init__(self, fast, slow, gamma: float = 1.0, control: str = "max", monotone: bool = False):
        self.fast = (float(fast[0]), float(fast[1]))
        self.slow = (float(slow[0]), float(slow[1]))
        self.gamma = float(gamma)
        self.control = self._check_control(control)
        self.monotone = bool(monotone)
        self.negative_costate = 0.0
        self._tables = {}

    def _rates(self, grid):
        key = (grid.lo, grid.hi, grid.shape)
        if key not in self._tables:
            q = grid.axes[0]
            a = _flow_rate(q, self.fast[0], self.fast[1], self.gamma)
            b = _flow_rate(q, self.slow[0], self.slow[1], self.gamma)
            if self.monotone:
                alpha = np.abs(np.maximum(a, b) if self.control == "max" else np.minimum(a, b))
            else:
                alpha = np.maximum(np.abs(a), np.abs(b))
            self._tables = {key: (a, b, alpha.reshape(1, -1))}
        return self._tables[key]

    def dissipation(self, grid):
        return self._rates(grid)[2]

    def hamiltonian(self, grid, box, t, p):
        a, b, _ = self._rates(grid)
        a, b = a[box[0]], b[box[0]]
        p0 = p[0]
        if self.monotone:
            self.negative_costate = min(self.negative_costate, float(p0.min()))
        pa, pb = p0 * a, p0 * b
        return np.maximum(pa, pb) if self.control == "max" else np.minimum(pa, pb)

    def __repr__(self):
        return (f"BeliefSystem(fast={self.fast}, slow={self.slow}, gamma={self.gamma}, control={self.control!r}, "
                f"monotone={self.monotone})")


@njit(cache=True, parallel=True, fastmath=True)
def _joint_hamiltonian(p, start, bshape, ny, qaxis, gq, ev, Ls, Dl, maximise, out):
    """H over a box of the (x, y, q) grid: p (3, ncell) in box order, out (ncell,).

    ev (nxy, 2, nh) = v (cos u, sin u) of each cell's heading samples, Ls (nxy, nh) = P(u|λ'), Dl = P(u|λ*) - P(u|λ')
    (so q' = gq(q) Dl / (Ls + q Dl), gq = gamma q (1 - q)). H = max (maximise) or min over the samples of
    p_x ev_x + p_y ev_y + p_q q'. The inner loop runs along q (the contiguous axis), one heading at a time.
    """
    nbx, nby, nbq = bshape[0], bshape[1], bshape[2]
    nh = Ls.shape[1]
    q0 = start[2]
    for r in prange(nbx * nby):
        ix = r // nby + start[0]
        iy = r % nby + start[1]
        cxy = ix * ny + iy
        o = r * nbq
        for kq in range(nbq):
            out[o + kq] = -1e300 if maximise else 1e300
        for j in range(nh):
            lo = Ls[cxy, j]
            d = Dl[cxy, j]
            ex = ev[cxy, 0, j]
            ey = ev[cxy, 1, j]
            if maximise:
                for kq in range(nbq):
                    c = o + kq
                    den = max(lo + qaxis[q0 + kq] * d, 1e-300)
                    v = p[0, c] * ex + p[1, c] * ey + p[2, c] * gq[q0 + kq] * d / den
                    out[c] = max(out[c], v)
            else:
                for kq in range(nbq):
                    c = o + kq
                    den = max(lo + qaxis[q0 + kq] * d, 1e-300)
                    v = p[0, c] * ex + p[1, c] * ey + p[2, c] * gq[q0 + kq] * d / den
                    out[c] = min(out[c], v)


@njit(cache=True, parallel=True)
def _joint_dissipation(nx, ny, qaxis, gq, ev, Lo, Dl, out):
    """Per-cell bounds of |f_i| over the heading samples: out (3, nx, ny, nq)."""
    nh = Lo.shape[1]
    nq = qaxis.shape[0]
    for r in prange(nx * ny):
        ix = r // ny
        iy = r % ny
        ax = 0.0
        ay = 0.0
        for j in range(nh):
            ax = max(ax, abs(ev[r, 0, j]))
            ay = max(ay, abs(ev[r, 1, j]))
        for kq in range(nq):
            q = qaxis[kq]
            aq = 0.0
            for j in range(nh):
                den = max(Lo[r, j] + q * Dl[r, j], 1e-300)
                aq = max(aq, abs(gq[kq] * Dl[r, j] / den))
            out[0, ix, iy, kq] = ax
            out[1, ix, iy, kq] = ay
            out[2, ix, iy, kq] = aq


class JointBeliefSystem(System):
    """(x, y, q) dynamics under the headings δ-likely under λ*: x' = v (cos u, sin u), q' as in `BeliefSystem`.

    grid axes (h_x, h_y, q = P(λ*)). At every (x, y) cell the allowed arcs {u : P(u|x;λ*) >= δ} are found exactly
    (`reach.allowed_arcs_many`) and sampled by `n_headings` headings, arc ends included; H = max (control "max")
    or min ("min") over them of p . f. Sampling inside the true set never adds a heading that is not allowed.
    """

    ndim_min = 3

    def __init__(self, human, lam: int, grid: Grid, delta: float, gamma: float = 1.0, control: str = "max",
                 n_headings: int = 48, arc_samples: int = 180):
        if grid.ndim != 3:
            raise GridError(f"the joint belief analysis needs an (x, y, P(λ*)) grid, got {grid.ndim}-D")
        self.human, self.lam, self.grid = human, int(lam), grid
        self.delta, self.gamma = float(delta), float(gamma)
        self.control = self._check_control(control)
        self.n_headings = int(n_headings)
        X, Y = np.meshgrid(grid.axes[0], grid.axes[1], indexing="ij")
        pos = np.stack([X.ravel(), Y.ravel()], axis=1)
        self.headings = headings_for(human, self.lam, pos, delta, self.n_headings, arc_samples)
        if np.all(np.isnan(self.headings)):
            raise _no_allowed_heading(human, self.lam, delta, " anywhere on the grid")
        nxy, nh = self.headings.shape
        none = np.isnan(self.headings[:, 0])
        u = np.where(np.isnan(self.headings), 0.0, self.headings)
        L = np.asarray(human.likelihood_at(u.ravel(), np.repeat(pos, nh, axis=0)), dtype=float).reshape(nxy, nh, -1)
        self.Ls = np.ascontiguousarray(L[:, :, self.lam])
        self.Lo = np.ascontiguousarray(L[:, :, 1 - self.lam])
        v = float(human.speed)
        self.ev = np.ascontiguousarray(np.stack([v * np.cos(u), v * np.sin(u)], axis=1))
        # a cell without allowed headings: the person cannot be there under λ*; keep it inert (f = 0)
        self.ev[none] = 0.0
        self.Ls[none] = 1.0
        self.Lo[none] = 1.0
        self.Dl = np.ascontiguousarray(self.Ls - self.Lo)
        self.qaxis = np.ascontiguousarray(grid.axes[2])
        self.gq = np.ascontiguousarray(self.gamma * self.qaxis * (1.0 - self.qaxis))
        self._alpha = None

    def with_control(self, control: str) -> "JointBeliefSystem":
        """The same system (shared tables) with the other control."""
        other = object.__new__(JointBeliefSystem)
        other.__dict__.update(self.__dict__)
        other.control = self._check_control(control)
        return other

    def check_grid(self, grid):
        if grid is not self.grid and (grid.shape != self.grid.shape or grid.lo != self.grid.lo):
            raise GridError("a JointBeliefSystem must be solved on the grid it was built for")

    def dissipation(self, grid):
        if self._alpha is None:
            nx, ny, nq = grid.shape
            out = np.empty((3, nx, ny, nq))
            _joint_dissipation(nx, ny, self.qaxis, self.gq, self.ev, self.Lo, self.Dl, out)
            self._alpha = out
        return self._alpha

    def hamiltonian(self, grid, box, t, p):
        bshape = p.shape[1:]
        pf = np.ascontiguousarray(p.reshape(3, -1))
        out = np.empty(pf.shape[1])
        _joint_hamiltonian(pf, np.array([b.start for b in box], dtype=np.int64), np.array(bshape, dtype=np.int64),
                           grid.shape[1], self.qaxis, self.gq, self.ev, self.Lo, self.Dl,
                           self.control == "max", out)
        return out.reshape(bshape)

    def __repr__(self):
        return (f"JointBeliefSystem({self.human!r}, λ*={self.lam}, delta={self.delta}, gamma={self.gamma}, "
                f"control={self.control!r})")


def headings_for(human, lam, positions, delta, n_headings: int = 48, arc_samples: int = 180) -> np.ndarray:
    """Allowed heading samples {u : P(u|x;λ*) >= δ} at each position: (M, 2) -> (M, n_headings), nan where none."""
    pos = as_positions(positions)
    onehot = np.zeros(human.n_lambda)
    onehot[lam] = 1.0
    arcs = allowed_arcs_many(human, onehot, pos, delta, n_samples=arc_samples)
    return _arc_headings(arcs, n_headings)


# ---------------------------------------------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------------------------------------------

@dataclass
class BeliefPath:
    """An observation sequence and the belief it produces.

    times (N,) s; headings (N,) rad (heading held from times[i] to times[i + 1]; the last is repeated);
    positions (N, 2) m (None for a 1-D belief analysis, where the position does not matter); beliefs (N, K)
    ordered by λ; q (N,) = P(λ*); reached_at: the time (s) q first reaches the target along this path (inf if
    not before its end).
    """

    kind: str
    times: np.ndarray
    headings: np.ndarray
    beliefs: np.ndarray
    q: np.ndarray
    positions: np.ndarray | None
    reached_at: float

    def __repr__(self):
        return (f"BeliefPath({self.kind}, {len(self.times)} samples over {self.times[-1]:.3g} s, "
                f"reached_at={self.reached_at:.4g} s, headings in [{np.min(self.headings):.3g}, "
                f"{np.max(self.headings):.3g}] rad)")


@dataclass
class HJValues:
    """HJ value data of one computation (control "max" for t_min, "min" for t_max), for plotting and checks.

    grid: the grid (1-D over q, or (x, y, q)); times (T,) s of the stored `values` (T, *grid.shape) (every output
    time for a 1-D problem, a few snapshots for the joint one; W(τ, z) <= 0 where the target is reached by τ);
    arrival (grid.shape): the first τ at which each state is in the tube, i.e. the minimum ("max" control) or the
    maximum ("min") time to the target from that state, inf where not within the computed horizon;
    final: W at the last computed time; point_values: W(τ, z0) at every output time `point_times`.
    """

    control: str
    grid: Grid
    times: np.ndarray
    values: np.ndarray
    arrival: np.ndarray
    final: np.ndarray
    final_time: float
    point_times: np.ndarray
    point_values: np.ndarray
    stats: dict = field(default_factory=dict)


@dataclass
class BeliefTimes:
    """The answer of `analyze_belief_times`.

    t_min, t_max: seconds (inf where the target is not reached within the horizon; then reason_min / reason_max
    say why, else they are None); fastest / slowest: the observation sequences realising them (`BeliefPath`);
    values_fast / values_slow: the HJ value data (`HJValues`); closed_form: the closed-form answer when the policy
    does not depend on the position (else None); method: "belief" (1-D in q) or "joint" ((x, y, q)).
    """

    t_min: float
    t_max: float
    reason_min: str | None
    reason_max: str | None
    fastest: BeliefPath
    slowest: BeliefPath
    values_fast: HJValues
    values_slow: HJValues
    closed_form: ClosedFormTimes | None
    method: str
    true_lambda: int
    label: str
    prior: np.ndarray
    target: float
    delta: float
    gamma: float
    horizon: float
    position: np.ndarray
    grid: Grid
    stats: dict = field(default_factory=dict)

    def plot(self, path=None, **kwargs):
        """The belief over time along both sequences with the target line (`reach.analysis_plots.plot_belief_times`)."""
        from .analysis_plots import plot_belief_times
        return plot_belief_times(self, path=path, **kwargs)

    def summary(self) -> str:
        """A few lines: the times, their sequences and (when there is one) the closed form."""
        def fmt(t):
            return "inf" if not np.isfinite(t) else f"{t:.4g} s"

        lines = [f"belief P(λ*={self.true_lambda}, {self.label}) from {self.prior[self.true_lambda]:g} to "
                 f"{self.target:g}, δ = {self.delta:g} 1/rad, gamma = {self.gamma:g} 1/s ({self.method}, "
                 f"grid {self.grid.shape})",
                 f"  t_min = {fmt(self.t_min)}" + (f"  ({self.reason_min})" if self.reason_min else ""),
                 f"  t_max = {fmt(self.t_max)}" + (f"  ({self.reason_max})" if self.reason_max else "")]
        for p in (self.fastest, self.slowest):
            lines.append(f"  {p.kind}: headings {np.degrees(p.headings[0]):.4g} deg at t=0 "
                         f"(range {np.degrees(np.min(p.headings)):.4g} to {np.degrees(np.max(p.headings)):.4g} deg), "
                         f"path reaches the target at {fmt(p.reached_at)}")
        cf = self.closed_form
        if cf is not None:
            lines.append(f"  closed form: t_min = {fmt(cf.t_min)} (u = {np.degrees(cf.heading_fast):.4g} deg, "
                         f"r = {cf.ratio_fast:.4g}), t_max = {fmt(cf.t_max)} (u = {np.degrees(cf.heading_slow):.4g} "
                         f"deg, r = {cf.ratio_slow:.4g})")
        return "\n".join(lines)

    def __repr__(self):
        return (f"BeliefTimes(t_min={self.t_min:.4g}, t_max={self.t_max:.4g}, method={self.method!r}, "
                f"grid={self.grid.shape})")


# ---------------------------------------------------------------------------------------------------------------
# the tube computation
# ---------------------------------------------------------------------------------------------------------------

def _interp_point(grid, values, point):
    """Multilinear interpolation of grid values (*shape) at one point (clamped to the grid)."""
    idx, wts = [], []
    for d in range(grid.ndim):
        s = (point[d] - grid.lo[d]) / grid.spacing[d]
        s = min(max(s, 0.0), grid.shape[d] - 1.0)
        i = min(int(math.floor(s)), grid.shape[d] - 2)
        idx.append(i)
        wts.append(s - i)
    out = 0.0
    for corner in range(1 << grid.ndim):
        w = 1.0
        ii = []
        for d in range(grid.ndim):
            bit = (corner >> d) & 1
            w *= wts[d] if bit else 1.0 - wts[d]
            ii.append(idx[d] + bit)
        if w:
            out += w * values[tuple(ii)]
    return out


def _tube(system, grid, l0, z0, horizon, output_dt, settings, keep_all, n_snapshots, extra):
    """Backward reachable tube of {l0 <= 0} up to `horizon`, in chunks of output times.

    Returns HJValues; stops early once z0 is reached and the tube has run `extra` (fraction) longer, so that the
    arrival field is known around z0's optimal path.
    """
    n_out = max(1, int(math.ceil(horizon / output_dt - 1e-9)))
    times = np.minimum(np.arange(n_out + 1) * output_dt, horizon)
    arrival = np.where(l0 <= 0, 0.0, np.inf)
    prev = np.array(l0, dtype=float)
    w_prev = _interp_point(grid, prev, z0)
    point_t, point_w = [0.0], [w_prev]
    store_t, store_v = [0.0], [prev.astype(np.float32) if not keep_all else prev.copy()]
    snap_every = max(1, (len(times) - 1) // max(n_snapshots - 1, 1))
    hit, stop_at = None, horizon
    chunk = 25
    k = 0
    stats = {"steps": 0, "solve_calls": 0, "wall": 0.0}
    t0 = _time.perf_counter()
    V = prev
    while k < len(times) - 1 and times[k] < stop_at - 1e-12:
        sel = times[k:min(k + chunk, len(times) - 1) + 1]
        sel = sel[sel <= stop_at + output_dt * 0.5 + 1e-12] if hit is not None else sel
        if len(sel) < 2:
            break
        sol = solve(system, grid, V, sel - sel[0], settings)
        stats["steps"] += sol.stats.get("steps", 0)
        stats["solve_calls"] += 1
        for j in range(1, len(sel)):
            cur = sol.values[j]
            tk, tprev = sel[j], sel[j - 1]
            new = np.isinf(arrival) & (cur <= 0)
            if new.any():
                pv = prev[new]
                cv = cur[new]
                frac = np.where(pv > 0, pv / np.maximum(pv - cv, 1e-300), 1.0)
                arrival[new] = tprev + (tk - tprev) * np.clip(frac, 0.0, 1.0)
            w = _interp_point(grid, cur, z0)
            point_t.append(tk)
            point_w.append(w)
            if hit is None and w <= 0:
                hit = tprev + (tk - tprev) * (w_prev / (w_prev - w) if w_prev > w else 1.0)
                stop_at = min(horizon, max(hit * (1.0 + extra), hit + 5 * output_dt))
            w_prev = w
            prev = cur
            idx = k + j
            if keep_all:
                store_t.append(tk)
                store_v.append(cur.copy())
            elif idx % snap_every == 0:
                store_t.append(tk)
                store_v.append(cur.astype(np.float32))
        V = sol.values[-1]
        k += len(sel) - 1
        del sol
    stats["wall"] = _time.perf_counter() - t0
    if not keep_all and store_t[-1] != point_t[-1]:
        store_t.append(point_t[-1])
        store_v.append(prev.astype(np.float32))
    return HJValues(control=system.control, grid=grid, times=np.array(store_t), values=np.array(store_v),
                    arrival=arrival, final=np.array(prev), final_time=float(point_t[-1]),
                    point_times=np.array(point_t), point_values=np.array(point_w), stats=stats), hit


# ---------------------------------------------------------------------------------------------------------------
# observation sequences from the value data
# ---------------------------------------------------------------------------------------------------------------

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


# ---------------------------------------------------------------------------------------------------------------
# the analysis
# ---------------------------------------------------------------------------------------------------------------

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

    human: a two-hypothesis `reach` model; prior: (P(λ=0), P(λ=1)); true_lambda: index or label of the
    hypothesised truth λ*; delta: density threshold (1/rad): the person shows only headings with
    P(u | x; λ*) >= δ; target: the belief P(λ*) in (0, 1) to reach; gamma: observation rate (1/s).

    method: "belief" (1-D in q = P(λ*), for a position-independent policy), "joint" ((x, y, q), the person
    starting at `position`), or "auto" (belief when the policy does not depend on the position).
    grid: a 1-D grid over q (method "belief") or an (x, y, q) grid; by default q in [0, 1] with `belief_cells`
    points (201 for "belief", 51 for "joint") and, for "joint", an (x, y) window of spacing `cell` (m, default 0.2) and
    half-width speed * horizon + `pad` around `position`. horizon (s): how long to look (default 30 s for
    "belief", 6 s for "joint"); a time not reached by then is inf, with the reason.
    output_dt: spacing (s) of the output times whose crossings are interpolated (0.02 / 0.05 s);
    settings: solver settings (scheme, integrator, cfl, dissipation; mode, direction and active box are set here:
    "tube", "backward", off);
    n_headings: allowed heading samples per cell ("joint"); path_dt: step (s) of the sequences
    (0.01 / 0.05 s; the heading is held over a step, the belief integrated in log-odds, the hit time inside the
    last step in closed form); n_snapshots: stored value slices of a joint computation (1-D stores every output
    time);
    monotone: in the 1-D problem, bound the dissipation by the rate the value's monotonicity in q makes active
    (see `BeliefSystem`; False gives the plain bound max(|f_fast|, |f_slow|), stiff for t_max).
    position (m) is used by "joint" only.

    Returns a `BeliefTimes` (the HJ formulation: see the module docstring and the README, section "Prediction analysis").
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
