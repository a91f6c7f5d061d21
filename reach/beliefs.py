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
    """The belief checked: finite, non-negative, each row summing to one within 1e-6.

    Parameters
    ----------
    belief : array_like, shape (..., K)
        One or more beliefs over K hypotheses.
    n_lambda : int
        K, the number of hypotheses.
    name : str
        What to call the belief in the error message.

    Returns
    -------
    numpy.ndarray, shape (..., K)
        The belief as float64, each row renormalised exactly (tiny negative rounding errors above -1e-12 are
        clipped to zero).

    Raises
    ------
    ModelError
        Naming the belief, when it has the wrong length, is not finite, has negative entries or does not sum
        to one.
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
    """Posterior P+(λ) after observing a heading at a position under `model`.

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    belief : array_like, shape (K,) or (N, K)
        Prior belief(s).
    heading : float or array_like, shape (N,)
        Observed heading(s), rad.
    position : array_like, shape (2,) or (N, 2)
        Position(s) of the observation, m.

    Returns
    -------
    numpy.ndarray, shape (K,) or (N, K)
        P+(λ) ∝ P(u | x; λ) P(λ): (K,) for a scalar heading, (2,) position and (K,) belief; otherwise the
        inputs are paired element-wise (broadcasting size-1 inputs) and give (N, K). If every hypothesis gives
        the heading zero density the belief is returned unchanged.

    Raises
    ------
    ModelError
        When a belief is invalid or the inputs do not pair up.
    """
    b, lik, scalar = _paired(model, belief, heading, position)
    post = _posterior_from_likelihood(b, lik)
    return post[0] if scalar else post


def posterior_table(model: HumanModel, beliefs, headings, positions) -> np.ndarray:
    """P+(λ) for every position and every heading.

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    beliefs : array_like, shape (K,) or (M, K)
        One prior for all positions, or one per position.
    headings : array_like, shape (H,)
        Headings, rad.
    positions : array_like, shape (M, 2)
        Positions, m.

    Returns
    -------
    numpy.ndarray, shape (M, H, K)
        The posterior after observing each heading at each position.
    """
    lik = model.likelihood(headings, positions)
    b = validate_belief(beliefs, model.n_lambda)
    b = b[None, None, :] if b.ndim == 1 else b[:, None, :]
    return _posterior_from_likelihood(b, lik)


class IntrinsicChange:
    """k(P): an intrinsic drift of the belief (λ itself may change). Subclasses give `rate` and may give `flow`."""

    def rate(self, belief: np.ndarray) -> np.ndarray:
        """dP/dt from the intrinsic change alone.

        Parameters
        ----------
        belief : numpy.ndarray, shape (..., K)
            Belief(s).

        Returns
        -------
        numpy.ndarray, shape (..., K)
            k(P), 1/s.
        """
        raise NotImplementedError

    def flow(self, belief: np.ndarray, dt: float) -> np.ndarray:
        """The belief after `dt` seconds of dP/dt = k(P) alone (default: 8 RK4 steps).

        Parameters
        ----------
        belief : numpy.ndarray, shape (..., K)
            Belief(s) at the start.
        dt : float
            Duration, s.

        Returns
        -------
        numpy.ndarray, shape (..., K)
            The belief(s) after `dt`.
        """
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
    """k(P) = rate (reference - P): λ is redrawn from `reference` at `rate` (1/s). Exact flow: exponential relaxation.

    Parameters
    ----------
    reference : array_like, shape (K,)
        The belief λ is redrawn from (non-negative, summing to 1).
    rate : float
        Redraw rate, 1/s, >= 0 (stored as `mixing_rate`).

    Raises
    ------
    ModelError
        When `reference` is not a belief or `rate` is negative or not finite.
    """

    def __init__(self, reference, rate: float):
        ref = np.asarray(reference, dtype=float)
        self.reference = validate_belief(ref, ref.shape[-1] if ref.ndim else 0, "mixing reference")
        if not (np.ndim(rate) == 0 and np.isfinite(rate) and rate >= 0):
            raise ModelError(f"mixing rate must be finite and non-negative (1/s), got {rate!r}")
        self.mixing_rate = float(rate)

    def __repr__(self):
        return f"MixingToward(reference={self.reference.tolist()}, rate={self.mixing_rate:g})"

    def rate(self, belief):
        """dP/dt = rate (reference - P).

        Parameters
        ----------
        belief : numpy.ndarray, shape (..., K)
            Belief(s).

        Returns
        -------
        numpy.ndarray, shape (..., K)
            The intrinsic rate, 1/s.
        """
        return self.mixing_rate * (self.reference - np.asarray(belief, dtype=float))

    def flow(self, belief, dt):
        """The exact flow: reference + (P - reference) exp(-rate dt).

        Parameters
        ----------
        belief : numpy.ndarray, shape (..., K)
            Belief(s) at the start.
        dt : float
            Duration, s.

        Returns
        -------
        numpy.ndarray, shape (..., K)
            The belief(s) after `dt`.
        """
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
    """dP/dt = gamma (P+ - P) + k(P) for the observed heading at a position.

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    belief : array_like, shape (K,) or (N, K)
        Belief(s).
    heading : float or array_like, shape (N,)
        Observed heading(s), rad.
    position : array_like, shape (2,) or (N, 2)
        Position(s), m.
    gamma : float
        Observation rate, 1/s, >= 0.
    intrinsic : IntrinsicChange, optional
        Intrinsic change k(P); default none.

    Returns
    -------
    numpy.ndarray, shape (K,) or (N, K)
        dP/dt, 1/s; shapes as in `bayes_update`.

    Raises
    ------
    ModelError
        When `gamma`, `intrinsic` or a belief is invalid.
    """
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
    """Exact solution after time t of dP/dt = gamma (P+ - P) with fixed likelihoods L.

    Parameters
    ----------
    belief : array_like, shape (N, K) or (K,)
        Beliefs at time 0.
    likelihoods : array_like, shape (N, K) or (K,)
        P(u|x;λ) of the held heading and position, 1/rad.
    gamma_dt : float or array_like, shape (N,)
        gamma t (dimensionless).

    Returns
    -------
    numpy.ndarray, shape (N, K)
        The beliefs at time t.

    Notes
    -----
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
    substeps of at most `max_substep` seconds.

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    belief : array_like, shape (K,) or (N, K)
        Belief(s) at the start.
    heading : float or array_like, shape (N,)
        Held heading(s), rad.
    position : array_like, shape (2,) or (N, 2)
        Held position(s), m.
    dt : float
        Duration, s, >= 0.
    gamma : float
        Observation rate, 1/s, >= 0.
    intrinsic : IntrinsicChange, optional
        Intrinsic change k(P); default none.
    max_substep : float
        Longest splitting substep, s.

    Returns
    -------
    numpy.ndarray, shape (K,) or (N, K)
        The belief(s) after `dt`; shapes as in `bayes_update`.

    Raises
    ------
    ModelError
        When `dt`, `gamma`, `intrinsic` or a belief is invalid.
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

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    prior : array_like, shape (K,)
        The initial belief (non-negative, summing to 1).
    gamma : float
        Observation rate, 1/s, >= 0.
    intrinsic : IntrinsicChange, optional
        Intrinsic change k(P) of the belief; default none.
    mode : {"continuous", "bayes"}
        "continuous" integrates dP/dt = gamma (P+ - P) + k(P) over each observation's duration dt with the
        heading and position held fixed (`belief_flow`, exact for k = 0); "bayes" applies one discrete Bayes
        update per observation (dt then only drives k).

    Raises
    ------
    ModelError
        When `model` is not a `HumanModel`, `mode` is unknown, or `prior`, `gamma` or `intrinsic` is invalid.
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
        """The current belief, shape (K,) (a copy)."""
        return self._belief.copy()

    def reset(self, prior) -> None:
        """Restart from a new belief.

        Parameters
        ----------
        prior : array_like, shape (K,)
            The new belief.

        Raises
        ------
        ModelError
            When `prior` is not a belief of K entries.
        """
        self._belief = validate_belief(prior, self.model.n_lambda, "prior")

    def observe(self, position, heading, dt: float) -> np.ndarray:
        """Take in one observation: the person at `position` walked with `heading` for `dt`.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position of the observation, m.
        heading : float
            Observed heading, rad.
        dt : float
            How long the heading was held, s, >= 0.

        Returns
        -------
        numpy.ndarray, shape (K,)
            The updated belief (a copy).
        """
        if self.mode == "continuous":
            self._belief = belief_flow(self.model, self._belief, heading, position, dt, self.gamma, self.intrinsic)
        else:
            self._belief = bayes_update(self.model, self._belief, heading, position)
            if self.intrinsic is not None and dt > 0:
                self._belief = self.intrinsic.flow(self._belief, dt)
        return self.belief

    def observe_track(self, positions, times, min_step: float = 1e-6) -> np.ndarray:
        """Observe a recorded track.

        The heading of each segment is atan2 of its displacement, observed at the segment's start; a segment
        shorter than `min_step` carries no heading, so only k acts on it.

        Parameters
        ----------
        positions : array_like, shape (T, 2)
            Positions along the track, m.
        times : array_like, shape (T,)
            Their times, s, non-decreasing.
        min_step : float
            Shortest segment that carries a heading, m.

        Returns
        -------
        numpy.ndarray, shape (T, K)
            The belief after each point (row 0 is the belief before the track).

        Raises
        ------
        ModelError
            When the positions are malformed or the times are not T finite non-decreasing values.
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
