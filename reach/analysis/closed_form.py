"""The closed form of the belief's travel times when the policy does not depend on the position."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..beliefs import observation_flow, validate_belief
from ..controls import allowed_arcs
from ..errors import ModelError
from ..angles import TWO_PI, wrap_angle
from ..goal_directed_human import GoalDirectedHuman
from ..human_model import HumanModel
from ..rational_irrational_human import RationalIrrationalHuman

#: Default horizons (s): the 1-D belief problem is cheap; the joint one sizes its (x, y) window by it.
DEFAULT_HORIZON_BELIEF = 30.0
DEFAULT_HORIZON_JOINT = 6.0
#: Likelihood ratios within this of 1 count as 1 (the belief does not move).
RATIO_TOL = 1e-8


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

    Parameters
    ----------
    t_min : float
        Soonest time the belief P(λ*) reaches the target, s; inf when never.
    t_max : float
        Latest time it reaches the target, s; inf when it may never.
    heading_fast : float
        The most informative allowed heading (held constant), rad.
    heading_slow : float
        The least informative allowed heading, rad.
    ratio_fast : float
        Likelihood ratio P(u|λ*) / P(u|λ') of `heading_fast` (may be inf).
    ratio_slow : float
        Likelihood ratio of `heading_slow`.
    arcs : tuple
        The allowed headings {u : P(u|λ*) >= δ} as (start, end) arcs, rad.
    prior : float
        P(λ*) at the start.
    target : float
        The belief P(λ*) to reach.
    gamma : float
        Observation rate, 1/s.
    delta : float
        Density threshold δ, 1/rad.
    reason_min : str or None
        Why `t_min` is infinite (None when finite).
    reason_max : str or None
        Why `t_max` is infinite (None when finite).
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
        """Closed-form time for q = P(λ*) to go from p0 to p1 under a constant heading.

        Parameters
        ----------
        p0 : float
            Start belief, in (0, 1).
        p1 : float
            End belief, > p0.
        kind : {"fast", "slow"}
            Hold the fastest or the slowest allowed heading.

        Returns
        -------
        float
            The time, s; inf when it is never reached.
        """
        r = self.ratio_fast if kind == "fast" else self.ratio_slow
        return belief_travel_time(r, p0, p1, self.gamma)

    def belief_at(self, times, kind: str = "fast") -> np.ndarray:
        """q(t) = P(λ*) under a constant heading (exact flow).

        Parameters
        ----------
        times : array_like, shape (T,)
            Times since the start, s.
        kind : {"fast", "slow"}
            Hold the fastest or the slowest allowed heading.

        Returns
        -------
        numpy.ndarray, shape (T,)
            The belief P(λ*) at each time.
        """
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
    from scipy.optimize import minimize_scalar  # lazy: scipy.optimize costs ~0.5 s at import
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

    Parameters
    ----------
    human : HumanModel
        A two-hypothesis model whose P(u | λ) does not depend on x (e.g. `RationalIrrationalHuman` with a
        fixed nominal heading).
    prior : array_like, shape (2,)
        The belief at the start, ordered by λ.
    true_lambda : int or str
        Index or label of the hypothesised truth λ*.
    delta : float
        Density threshold, 1/rad, defining the allowed headings {u : P(u|λ*) >= δ}.
    target : float
        The belief P(λ*) to reach, in (0, 1).
    gamma : float
        Observation rate, 1/s.
    n_samples : int
        Headings sampled to find the allowed arcs.

    Returns
    -------
    ClosedFormTimes
        t_min, t_max (s, inf when never, with the reason), the extremal headings and the allowed arcs.

    Raises
    ------
    ModelError
        When the model depends on the position (use `reach.analyze_belief_times`) or an argument is invalid.

    Notes
    -----
    With r(u) = P(u|λ*) / P(u|λ'), the belief q = P(λ*) moves as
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
