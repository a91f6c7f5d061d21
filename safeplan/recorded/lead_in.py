"""The lead-in of a recorded track: the track extended backward in a straight line at its first velocity.

The ETH/UCY recordings annotate people only inside the camera's area, so a person can appear within a metre of the
robot of a window (`safeplan.recorded.window_scenarios`); a real robot's sensors would have seen them walk in.
With a lead-in, the person walks into view along the straight line of their first observed velocity instead;
the recorded samples stay as they are.
"""
from __future__ import annotations

import math

import numpy as np

from .ethucy import RecordingError

#: Samples from which `extend_backward` takes a track's first velocity (the first two or three: the mean velocity
#: over the first two steps, or the first step of a track of two samples).
FIRST_VELOCITY_SAMPLES = 3


def first_velocity(times, positions) -> np.ndarray:
    """A track's first observed velocity (vx, vy), m/s: the displacement from its first sample to its third (its
    second for a track of two samples) over the time between them.

    Parameters
    ----------
    times : array of float, shape (n,)
        Sample times, s, increasing; n >= 2.
    positions : array of float, shape (n, 2)
        Positions, m.

    Returns
    -------
    numpy.ndarray, shape (2,)
        The velocity, m/s.
    """
    t, p = np.asarray(times, dtype=float), np.asarray(positions, dtype=float)
    k = min(FIRST_VELOCITY_SAMPLES, len(t)) - 1
    if k < 1:
        raise RecordingError(f"a track needs two samples for its first velocity, got {len(t)}")
    return (p[k] - p[0]) / (t[k] - t[0])


def extend_backward(times, positions, lead_in: float, step: float):
    """A track extended backward by `lead_in` seconds in a straight line at its first velocity.

    The added samples lie `step` apart (the last one `step` before the first recorded sample, the first one
    exactly `lead_in` before it when `lead_in` is not a multiple of `step`), on the line through the first
    recorded position along `first_velocity`; the recorded samples follow unchanged.

    Parameters
    ----------
    times : array of float, shape (n,)
        Recorded sample times, s, increasing; n >= 2.
    positions : array of float, shape (n, 2)
        Recorded positions, m.
    lead_in : float
        How far back to extend, s (0: the track unchanged).
    step : float
        Spacing of the added samples, s (the recording's step).

    Returns
    -------
    tuple of numpy.ndarray
        (times of shape (n + m,), positions of shape (n + m, 2)) with the m = ceil(lead_in / step) added samples
        first (none when `lead_in` is below 1e-9 steps), and the first velocity (vx, vy), m/s.
    """
    t, p = np.asarray(times, dtype=float), np.asarray(positions, dtype=float)
    v = first_velocity(t, p)
    m = math.ceil(lead_in / step - 1e-9)
    if m <= 0:
        return t, p, v
    back = step * np.arange(m, 0, -1, dtype=float)
    back[0] = min(back[0], lead_in)
    return np.concatenate([t[0] - back, t]), np.vstack([p[0] - back[:, None] * v, p]), v
