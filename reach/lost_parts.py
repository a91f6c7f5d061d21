"""Parts of a predicted set that vanish numerically while the rest of it survives: `first_lost_part`.

A forward reachable set in set mode never loses a part in the exact equation: every state has an admissible
heading (where none is δ-likely, the BA-FRS allows every heading), so every state of the set at one time has a
successor at the next. On the grid, a part thinner than a cell can still vanish (the Lax-Friedrichs dissipation
lifts V above 0 at its nodes) while another part survives; the set is then non-empty, but smaller than the exact
one. `first_lost_part` finds the first output time at which a connected part of the (x, y) set has no node of the
next output's set within the distance the person can walk in between.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

__all__ = ["first_lost_part"]


def first_lost_part(projection, times, spacing, speed: float) -> int | None:
    """The first output index at which a part of the set {P <= 0} of the previous output has no successor.

    Parameters
    ----------
    projection : array_like, shape (T, nx, ny)
        The (x, y) projection of the values at each output time (the minimum over the other axes), in the units
        of V; the set at time k is {projection[k] <= 0}.
    times : array_like, shape (T,)
        The output times, s, increasing.
    spacing : array_like, shape (2,)
        The grid spacing along x and y, m.
    speed : float
        The largest speed of the person, m/s.

    Returns
    -------
    int or None
        The first k >= 1 at which some connected part (8-neighbour) of {projection[k - 1] <= 0} has no node of
        {projection[k] <= 0} within ceil(speed (times[k] - times[k - 1]) / min(spacing)) + 1 cells (Chebyshev
        distance); None when every part has a successor at every time. A set that vanishes altogether counts.
    """
    P = np.asarray(projection)
    t = np.asarray(times, dtype=float)
    h = float(np.min(spacing))
    eight = np.ones((3, 3), dtype=bool)
    prev = P[0] <= 0.0
    for k in range(1, len(t)):
        cur = P[k] <= 0.0
        if prev.any():
            labels, n = ndimage.label(prev, structure=eight)
            r = math.ceil(speed * (t[k] - t[k - 1]) / h) + 1
            near = ndimage.maximum_filter(cur, size=2 * r + 1, mode="constant", cval=False)
            if np.unique(labels[near & prev]).size < n:
                return k
        prev = cur
    return None
