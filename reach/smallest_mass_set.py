"""The smallest set of grid cells holding a given probability: the threshold ε of {p >= ε}.

The Bayesian predictor (`reach.bayes`) outlines {p >= ε} at each time; ε is the cell value at which the mass of
the cells sorted by decreasing value first reaches the requested mass.
"""
from __future__ import annotations

import numpy as np


def mass_threshold(probs, mass: float) -> float:
    """ε such that {probs >= ε} is the smallest set of cells holding `mass` (of a total of one).

    Parameters
    ----------
    probs : array_like
        Probability of each cell (any shape), non-negative, summing to at most one.
    mass : float
        The probability the set must hold, in (0, 1).

    Returns
    -------
    float
        The value at which the cumulative sum of the values sorted in decreasing order first reaches `mass`.
        If the cells hold less than `mass` in total (mass left the grid), the smallest positive value (the
        whole support); 0 when no value is positive.
    """
    p = np.sort(np.asarray(probs, dtype=float).ravel())[::-1]
    cum = np.cumsum(p)
    k = int(np.searchsorted(cum, mass * (1 - 1e-12)))
    if k >= len(p):
        positive = p[p > 0]
        return float(positive[-1]) if len(positive) else 0.0
    return float(p[k])
