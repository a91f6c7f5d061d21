"""The belief-resolution allowance of the BA-FRS: `belief_allowance`.

On a belief grid of spacing db the BA-FRS's (x, y) projection converges from below, at first order: the thin,
contracting slab of beliefs is eroded by the scheme, and the set falls short of the converged one by up to about
rate * v * (t - t0) * db * (the belief's rate of change). `BELIEF_LAG_RATE` bounds the rate of that lag measured
by benchmarks/study_bafrs_resolution.py over the shipped configurations (γ = 1 / s; at most 3.3 at the last
time); with the reference's own last refinement step added the largest is 5.6, which `BELIEF_SAFETY` covers
(4.5 x 1.5 = 6.75). By default
`reach.BAFRSPredictor` grows every set by the allowance on top of its xy margin (docs/guide/bafrs_numerics.md,
"The belief resolution").
"""
from __future__ import annotations

import numpy as np

#: The lag of the set per (m/s of top speed x s since the measurement x belief spacing x 1/s of belief rate).
BELIEF_LAG_RATE = 4.5
#: The factor by which the allowance exceeds the measured lag.
BELIEF_SAFETY = 1.5

__all__ = ["BELIEF_LAG_RATE", "BELIEF_SAFETY", "belief_allowance"]


def belief_allowance(speed: float, elapsed, belief_spacing: float, gamma: float = 1.0,
                     rate: float = BELIEF_LAG_RATE) -> np.ndarray:
    """The outward allowance (m) for the belief resolution of a BA-FRS at the given times since the measurement.

    Parameters
    ----------
    speed : float
        The person's top speed, m/s.
    elapsed : array_like, shape (T,)
        Times since the measurement, s (negative values count as 0).
    belief_spacing : float
        Spacing of the belief axes, probability (1 / (belief_cells - 1) on the automatic window).
    gamma : float
        The rate at which the belief moves, 1/s: the observation rate γ plus the rate of an intrinsic change. The
        allowance is proportional to it (measured: the lag at γ = 0.25 and 0.5 / s is 0.11-0.38 times the lag at
        1 / s, at 2 / s 0.85-1.16 times), and zero for a belief that does not move.
    rate : float
        The lag of the set per (m/s x s x belief spacing), dimensionless; default `BELIEF_LAG_RATE`.

    Returns
    -------
    numpy.ndarray, shape (T,)
        BELIEF_SAFETY * rate * speed * elapsed * belief_spacing * gamma (gamma in 1/s), m: zero at the
        measurement, growing linearly with the time since it.
    """
    el = np.maximum(np.asarray(elapsed, dtype=float), 0.0)
    return BELIEF_SAFETY * float(rate) * float(speed) * el * float(belief_spacing) * max(float(gamma), 0.0)
