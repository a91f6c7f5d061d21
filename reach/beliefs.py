"""Beliefs P(λ) over a model's hypotheses: validation, Bayes' rule, and the continuous belief dynamics.

The belief is a probability vector over the K hypotheses of a `HumanModel`, ordered by λ (so for
`RationalIrrationalHuman` a prior (0.1, 0.9) means P(λ=0) = 0.1). Observing a heading u at x gives the
posterior P+(λ) = P(u|x;λ) P(λ) / sum_λ' P(u|x;λ') P(λ') (Bayes' rule). In continuous time the belief moves as

    dP/dt = gamma (P+(u, x, P) - P) + k(P)

with gamma the observation rate (1/s) and k an optional intrinsic change of λ (e.g. `MixingToward`).
With the heading and position held fixed over a step and k = 0 this ODE has an exact solution
(`observation_flow`): log P(λ) moves along the likelihood vector, P(t) ∝ P(0) exp(s L) with s(t) solving
log sum_λ P_λ(0) exp(s L_λ) = gamma t.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import ModelError
from .models import HumanModel, as_headings, as_positions

BELIEF_SUM_TOL = 1e-6


def validate_belief(belief, n_lambda: int, name: str = "belief") -> np.ndarray:
    """The belief as float64 of shape (..., K), checked: finite, non-negative, each row summing to one within 1e-6.

    Rows are renormalised exactly (tiny negative rounding errors above -1e-12 are clipped to zero).
    Raises ModelError naming the belief otherwise.
    """
    b = np.asarray(belief, dtype=float)
    if b.ndim == 0 or b.shape[-1] != n_lambda:
        raise ModelError(f"{name} {belief!r} must have {n_lambda} entries (one per hypothesis λ) on its last axis")
    if not np.all(np.isfinite(b)):
        raise ModelError(f"{name} {belief!r} is not finite")
    if np.any(b < -1e-12):
        raise ModelError(f"{name} {belief!r} has negative entries")
    sums = b.sum(axis=-1)
    if np.any(np.abs(sums - 1.0) > BELIEF_SUM_TOL):
        raise ModelError(f"{name} {belief!r} does not sum to one (sum {np.ravel(sums)[:4]})")
    b = np.clip(b, 0.0, None)
    return b / b.sum(axis=-1, keepdims=True)


def validate_belief_vector(belief, n_lambda: int, name: str = "belief") -> np.ndarray:
    """One belief: `validate_belief` of a single vector, as float64 of shape (K,).

    Raises ModelError naming the belief when it is not numeric, not one vector of K entries, or not a
    probability vector.
    """
    try:
        b = np.asarray(belief, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be {n_lambda} probabilities, got {belief!r}") from None
    if b.ndim != 1:
        raise ModelError(f"{name} must be one vector of {n_lambda} probabilities, got {belief!r} "
                         f"(shape {b.shape})")
    return validate_belief(b, n_lambda, name)


def _check_gamma(gamma) -> float:
    if not (np.ndim(gamma) == 0 and np.isfinite(gamma) and gamma >= 0):
        raise ModelError(f"gamma (the observation rate, 1/s) must be finite and non-negative, got {gamma!r}")
    return float(gamma)


def _posterior_from_likelihood(belief: np.ndarray, lik: np.ndarray) -> np.ndarray:
    """Bayes' rule with likelihoods `lik` (..., K); where every likelihood vanishes the belief is kept."""
    joint = lik * belief
    norm = joint.sum(axis=-1, keepdims=True)
    safe = norm > 0
    return np.where(safe, joint / np.where(safe, norm, 1.0), belief)


def _paired(model: HumanModel, belief, heading, position):
    """Broadcast (belief, heading, position) to N pairs; returns (belief (N,K), lik (N,K), scalar_input)."""
    h = as_headings(heading)
    pos = as_positions(position, "position")
    b = validate_belief(belief, model.n_lambda)
    scalar = np.ndim(heading) == 0 and np.ndim(position) == 1 and b.ndim == 1
    n = max(len(h), len(pos), 1 if b.ndim == 1 else b.shape[0])
    if len(h) not in (1, n) or len(pos) not in (1, n) or (b.ndim == 2 and b.shape[0] not in (1, n)) or b.ndim > 2:
        raise ModelError(f"cannot pair {len(h)} headings, {len(pos)} positions and beliefs of shape {b.shape}")
    h = np.broadcast_to(h, (n,))
    pos = np.broadcast_to(pos, (n, 2))
    b = np.broadcast_to(b, (n, model.n_lambda))
    return b, model.likelihood_at(h, pos), scalar


def bayes_update(model: HumanModel, belief, heading, position) -> np.ndarray:
    """Posterior P+(λ) after observing `heading` (radians) at `position` (metres) under `model`.

    Scalar heading, (2,) position and (K,) belief give (K,); headings (N,), positions (N, 2) and/or beliefs
    (N, K) are paired element-wise (broadcasting size-1 inputs) and give (N, K). If every hypothesis gives
    the heading zero density the belief is returned unchanged.
    """
    b, lik, scalar = _paired(model, belief, heading, position)
    post = _posterior_from_likelihood(b, lik)
    return post[0] if scalar else post


def posterior_table(model: HumanModel, beliefs, headings, positions) -> np.ndarray:
    """P+(λ) for every position and every heading: beliefs (K,) or (M, K), headings (H,), positions (M, 2) -> (M, H, K)."""
    lik = model.likelihood(headings, positions)
    b = validate_belief(beliefs, model.n_lambda)
    b = b[None, None, :] if b.ndim == 1 else b[:, None, :]
    return _posterior_from_likelihood(b, lik)


class IntrinsicChange:
    """k(P): an intrinsic drift of the belief (λ itself may change). Subclasses give `rate` and may give `flow`."""

    def rate(self, belief: np.ndarray) -> np.ndarray:
        """dP/dt from the intrinsic change alone, shape of `belief` (..., K), 1/s."""
        raise NotImplementedError

    def flow(self, belief: np.ndarray, dt: float) -> np.ndarray:
        """The belief after `dt` seconds of dP/dt = k(P) alone (default: 8 RK4 steps)."""
        p = np.asarray(belief, dtype=float)
        h = dt / 8
        for _ in range(8):
            k1 = self.rate(p)
            k2 = self.rate(p + 0.5 * h * k1)
            k3 = self.rate(p + 0.5 * h * k2)
            k4 = self.rate(p + h * k3)
            p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return p


class MixingToward(IntrinsicChange):
    """k(P) = rate (reference - P): λ is redrawn from `reference` at `rate` (1/s). Exact flow: exponential relaxation."""

    def __init__(self, reference, rate: float):
        ref = np.asarray(reference, dtype=float)
        self.reference = validate_belief(ref, ref.shape[-1] if ref.ndim else 0, "mixing reference")
        if not (np.ndim(rate) == 0 and np.isfinite(rate) and rate >= 0):
            raise ModelError(f"mixing rate must be finite and non-negative (1/s), got {rate!r}")
        self.mixing_rate = float(rate)

    def __repr__(self):
        return f"MixingToward(reference={self.reference.tolist()}, rate={self.mixing_rate:g})"

    def rate(self, belief):
        return self.mixing_rate * (self.reference - np.asarray(belief, dtype=float))

    def flow(self, belief, dt):
        return self.reference + (np.asarray(belief, dtype=float) - self.reference) * math.exp(-self.mixing_rate * dt)


def _check_intrinsic(intrinsic, n_lambda: int):
    if intrinsic is None:
        return None
    if not isinstance(intrinsic, IntrinsicChange):
        raise ModelError(f"intrinsic must be an IntrinsicChange (e.g. MixingToward), got {intrinsic!r}")
    ref = getattr(intrinsic, "reference", None)
    if ref is not None and ref.shape[-1] != n_lambda:
        raise ModelError(f"intrinsic reference {ref.tolist()} has {ref.shape[-1]} entries, the model {n_lambda}")
    return intrinsic


def belief_rate(model: HumanModel, belief, heading, position, gamma: float = 1.0,
                intrinsic: IntrinsicChange | None = None) -> np.ndarray:
    """dP/dt = gamma (P+ - P) + k(P) (1/s) for the observed heading at position; shapes as in `bayes_update`."""
    gamma = _check_gamma(gamma)
    intrinsic = _check_intrinsic(intrinsic, model.n_lambda)
    b, lik, scalar = _paired(model, belief, heading, position)
    rate = gamma * (_posterior_from_likelihood(b, lik) - b)
    if intrinsic is not None:
        rate = rate + intrinsic.rate(b)
    return rate[0] if scalar else rate


def _logsumexp_and_mean(log_p: np.ndarray, s: np.ndarray, lik: np.ndarray):
    """f(s) = log sum exp(log_p + s L) and f'(s) = E_w[L] with w = softmax(log_p + s L), rows of (N, K)."""
    a = log_p + s[:, None] * lik
    top = np.max(a, axis=1, keepdims=True)
    e = np.exp(a - top)
    z = e.sum(axis=1)
    f = top[:, 0] + np.log(z)
    slope = (e * lik).sum(axis=1) / z
    return f, slope, a


def observation_flow(belief, likelihoods, gamma_dt) -> np.ndarray:
    """Exact solution after time t of dP/dt = gamma (P+ - P) with fixed likelihoods L: beliefs (N, K) -> (N, K).

    `likelihoods` (N, K) are P(u|x;λ) of the held heading and position, `gamma_dt` = gamma t (scalar or (N,)).
    P(t) = softmax(log P(0) + s L), with s >= 0 the root of log sum_λ P_λ(0) exp(s L_λ) = gamma t, found by
    Newton's method from the right (the left side is convex and increasing in s, so the iterates decrease
    monotonically to the root). Rows whose likelihoods all vanish on the belief's support are kept.
    """
    p = np.atleast_2d(np.asarray(belief, dtype=float))
    lik = np.broadcast_to(np.atleast_2d(np.asarray(likelihoods, dtype=float)), p.shape)
    n = p.shape[0]
    c = np.broadcast_to(np.asarray(gamma_dt, dtype=float), (n,)).copy()
    with np.errstate(divide="ignore"):
        log_p = np.log(p)
    support = p > 0
    lik_on_support = np.where(support, lik, -np.inf)
    j = np.argmax(lik_on_support, axis=1)
    rows = np.arange(n)
    l_max = lik[rows, j]
    active = (l_max > 0) & (c > 0)
    out = p.copy()
    if not active.any():
        return out
    idx = np.nonzero(active)[0]
    lp, lk, cc = log_p[idx], lik[idx], c[idx]
    # starting point to the right of the root: f(s) >= log P_j + s L_j = c there
    s = (cc - log_p[idx, j[idx]]) / l_max[idx]
    todo = np.ones(len(idx), dtype=bool)
    for _ in range(100):
        f, slope, _ = _logsumexp_and_mean(lp[todo], s[todo], lk[todo])
        step = (f - cc[todo]) / slope
        step = np.maximum(step, 0.0)  # convexity: never step right of a point right of the root
        s_new = s[todo] - step
        done = (step <= 1e-14 * np.maximum(1.0, s_new)) | (np.abs(f - cc[todo]) <= 1e-15 * np.maximum(1.0, np.abs(f)))
        s[todo] = s_new
        still = np.nonzero(todo)[0][~done]
        todo[:] = False
        todo[still] = True
        if not todo.any():
            break
    a = lp + s[:, None] * lk
    a = a - a.max(axis=1, keepdims=True)
    e = np.exp(a)
    out[idx] = e / e.sum(axis=1, keepdims=True)
    return out


def belief_flow(model: HumanModel, belief, heading, position, dt: float, gamma: float = 1.0,
                intrinsic: IntrinsicChange | None = None, max_substep: float = 0.01) -> np.ndarray:
    """The belief after `dt` seconds of dP/dt = gamma (P+ - P) + k(P) with the heading and position held fixed.

    Exact when k = 0 (`observation_flow`); otherwise Strang splitting (half k, full observation, half k) on
    substeps of at most `max_substep` seconds. Shapes as in `bayes_update`.
    """
    gamma = _check_gamma(gamma)
    intrinsic = _check_intrinsic(intrinsic, model.n_lambda)
    if not (np.ndim(dt) == 0 and np.isfinite(dt) and dt >= 0):
        raise ModelError(f"dt must be a finite non-negative duration (s), got {dt!r}")
    b, lik, scalar = _paired(model, belief, heading, position)
    if intrinsic is None:
        out = observation_flow(b, lik, gamma * dt)
    else:
        n_sub = max(1, int(math.ceil(dt / max_substep - 1e-12)))
        h = dt / n_sub
        out = np.array(b, dtype=float)
        for _ in range(n_sub):
            out = intrinsic.flow(out, h / 2)
            out = observation_flow(out, lik, gamma * h)
            out = intrinsic.flow(out, h / 2)
        out = np.clip(out, 0.0, None)
        out = out / out.sum(axis=1, keepdims=True)
    return out[0] if scalar else out


class BeliefTracker:
    """Follows the belief along an observed path (the closed loop's estimator).

    mode "continuous" (default) integrates dP/dt = gamma (P+ - P) + k(P) over each observation's duration dt
    with the heading and position held fixed (`belief_flow`, exact for k = 0); mode "bayes" applies one
    discrete Bayes update per observation (dt then only drives k).
    """

    def __init__(self, model: HumanModel, prior, gamma: float = 1.0, intrinsic: IntrinsicChange | None = None,
                 mode: str = "continuous"):
        if not isinstance(model, HumanModel):
            raise ModelError(f"model must be a HumanModel, got {model!r}")
        if mode not in ("continuous", "bayes"):
            raise ModelError(f"mode must be 'continuous' or 'bayes', got {mode!r}")
        self.model = model
        self.gamma = _check_gamma(gamma)
        self.intrinsic = _check_intrinsic(intrinsic, model.n_lambda)
        self.mode = mode
        self._belief = validate_belief(prior, model.n_lambda, "prior")
        if self._belief.ndim != 1:
            raise ModelError(f"prior must be one belief of {model.n_lambda} entries, got shape {self._belief.shape}")

    @property
    def belief(self) -> np.ndarray:
        """The current belief (K,) (a copy)."""
        return self._belief.copy()

    def reset(self, prior) -> None:
        self._belief = validate_belief(prior, self.model.n_lambda, "prior")

    def observe(self, position, heading, dt: float) -> np.ndarray:
        """Take in one observation: the person at `position` (m) walked with `heading` (rad) for `dt` s; returns the belief."""
        if self.mode == "continuous":
            self._belief = belief_flow(self.model, self._belief, heading, position, dt, self.gamma, self.intrinsic)
        else:
            self._belief = bayes_update(self.model, self._belief, heading, position)
            if self.intrinsic is not None and dt > 0:
                self._belief = self.intrinsic.flow(self._belief, dt)
        return self.belief

    def observe_track(self, positions, times, min_step: float = 1e-6) -> np.ndarray:
        """Observe a recorded track: positions (T, 2) m at times (T,) s; returns the beliefs (T, K) after each point.

        The heading of each segment is atan2 of its displacement, observed at the segment's start; a segment
        shorter than `min_step` metres carries no heading, so only k acts on it.
        """
        pos = as_positions(positions)
        t = np.asarray(times, dtype=float).reshape(-1)
        if len(t) != len(pos) or np.any(np.diff(t) < 0) or not np.all(np.isfinite(t)):
            raise ModelError(f"times must be {len(pos)} finite non-decreasing values, got {times!r}")
        out = [self.belief]
        for k in range(1, len(pos)):
            d = pos[k] - pos[k - 1]
            dt = t[k] - t[k - 1]
            if np.hypot(*d) >= min_step:
                self.observe(pos[k - 1], math.atan2(d[1], d[0]), dt)
            elif self.intrinsic is not None and dt > 0:
                self._belief = self.intrinsic.flow(self._belief, dt)
            out.append(self.belief)
        return np.array(out)
