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

from .belief_checks import BELIEF_SUM_TOL, _check_gamma, validate_belief, validate_belief_vector  # noqa: F401
from .errors import ModelError
from .intrinsic import IntrinsicChange, MixingToward, _check_intrinsic  # noqa: F401
from .human_model import HumanModel
from .model_inputs import as_headings, as_positions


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
