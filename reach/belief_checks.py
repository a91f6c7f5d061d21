"""Checks of beliefs P(λ): probability vectors over a model's K hypotheses, and of the observation rate."""
from __future__ import annotations

import numpy as np

from .errors import ModelError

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
