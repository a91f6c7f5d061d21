"""Intrinsic belief change k(P): the hypothesis λ itself may change while the person walks.

The belief dynamics of `reach.beliefs` are dP/dt = gamma (P+(u, x, P) - P) + k(P); this module gives k.
`IntrinsicChange` is the interface (`rate`, and a `flow` integrated by RK4 unless a subclass gives it exactly);
`MixingToward` redraws λ from a reference belief at a constant rate (exponential relaxation).
"""
from __future__ import annotations

import math

import numpy as np

from .belief_checks import validate_belief
from .errors import ModelError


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
