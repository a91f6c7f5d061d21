"""The clear-start check of a recorded window: how close the people of a window come to the robot's start early on.

A window (`safeplan.recorded.find_windows`) is kept only when nobody comes within `clear_start` of the robot's
start during its first `CLEAR_SECONDS` seconds: a person who passes next to a robot that has barely started is a
contact that no planner can avoid. The people are checked as the window's scenario replays them: the recorded
samples, extended backward by the lead-in the window is chosen for (`window_samples`, the same samples
`safeplan.recorded.window_scenarios` writes). A replayed track is linear between samples, so its distance from a
fixed point over a time interval is computed exactly (`min_distance_from_point`), not on a time grid.
"""
from __future__ import annotations

import numpy as np

from .lead_in import extend_backward

#: The early part of a window that the clear-start check covers: [0, CLEAR_SECONDS] s after t0.
CLEAR_SECONDS = 1.0

#: Tracks whose first sample falls after t0 - LEAD_IN_AFTER s are the ones a lead-in extends.
LEAD_IN_AFTER = 1.0


def window_samples(times, positions, t0: float, duration: float, step: float, lead_in: float = 0.0):
    """The samples of one recorded track as a window's scenario replays it.

    The samples in [t0 - 1 s - step, t0 + duration + 2 s + step], times relative to t0; with `lead_in` > 0 and a
    track whose first sample falls after t0 - 1 s (and that has two samples or more there), extended backward by
    `lead_in` seconds at its first velocity (`extend_backward`).

    Parameters
    ----------
    times : array of float, shape (n,)
        The track's sample times, s (recording clock), increasing.
    positions : array of float, shape (n, 2)
        Its positions, m.
    t0 : float
        The window's start, s (recording clock).
    duration : float
        The window's length, s.
    step : float
        The recording's step, s (spacing of the added samples).
    lead_in : float
        Seconds to extend a late track backward by (0: as recorded).

    Returns
    -------
    tuple
        (times relative to t0 of shape (m,), positions of shape (m, 2), the first velocity (vx, vy) in m/s of an
        extended track or None); m may be 0 or 1.
    """
    tr_t, tr_p = np.asarray(times, dtype=float), np.asarray(positions, dtype=float)
    keep = (tr_t >= t0 - LEAD_IN_AFTER - step) & (tr_t <= t0 + duration + 2.0 + step)
    t, p = tr_t[keep] - t0, tr_p[keep]
    if lead_in > 0 and len(t) >= 2 and tr_t[0] > t0 - LEAD_IN_AFTER + 1e-9:
        t, p, v0 = extend_backward(t, p, lead_in, step)
        return t, p, v0
    return t, p, None


def clipped_polyline(times, positions, t_lo: float, t_hi: float):
    """The part of a track, linear between its samples, during [t_lo, t_hi].

    Parameters
    ----------
    times : array of float, shape (n,)
        Sample times, s, increasing.
    positions : array of float, shape (n, 2)
        Positions, m.
    t_lo, t_hi : float
        The time interval, s.

    Returns
    -------
    numpy.ndarray of shape (m, 2), m >= 2, or None
        The positions (m) at the start of the interval, at the samples inside it and at its end; None when the
        track is not present during the interval (n = 0 included).
    """
    t, p = np.asarray(times, dtype=float), np.asarray(positions, dtype=float).reshape(-1, 2)
    if len(t) == 0:
        return None
    a, b = max(t_lo, float(t[0])), min(t_hi, float(t[-1]))
    if a > b:
        return None
    inside = (t > a) & (t < b)
    ends = np.array([a, b])
    at = np.column_stack([np.interp(ends, t, p[:, k]) for k in range(2)])
    return np.vstack([at[:1], p[inside], at[1:]])


def polyline_segments(polylines) -> tuple:
    """The segments of polylines, stacked: (starts (m, 2), steps (m, 2), squared lengths (m,)), m."""
    polylines = [q for q in polylines if q is not None]
    if not polylines:
        return np.empty((0, 2)), np.empty((0, 2)), np.empty(0)
    seg0 = np.vstack([q[:-1] for q in polylines])
    seg = np.vstack([np.diff(q, axis=0) for q in polylines])
    return seg0, seg, np.einsum("ij,ij->i", seg, seg)


def distance_to_segments(point, segments) -> float:
    """The exact smallest distance (m) of a point from the segments of `polyline_segments` (inf for none)."""
    seg0, seg, length2 = segments
    if len(seg0) == 0:
        return float("inf")
    c = np.asarray(point, dtype=float)
    s = np.clip(np.einsum("ij,ij->i", c - seg0, seg) / np.maximum(length2, 1e-300), 0.0, 1.0)
    s[length2 == 0] = 0.0
    nearest = seg0 + s[:, None] * seg
    return float(np.min(np.hypot(*(nearest - c).T)))


def min_distance_from_point(point, times, positions, t_lo: float, t_hi: float) -> float:
    """The smallest distance of a track, linear between its samples, from a fixed point during [t_lo, t_hi].

    Parameters
    ----------
    point : array of float, shape (2,)
        The point, m.
    times : array of float, shape (n,)
        Sample times, s, increasing (n >= 1).
    positions : array of float, shape (n, 2)
        Positions, m.
    t_lo, t_hi : float
        The time interval, s.

    Returns
    -------
    float
        The exact minimum distance, m; inf when the track is not present during the interval (n = 0 included).
    """
    return distance_to_segments(point, polyline_segments([clipped_polyline(times, positions, t_lo, t_hi)]))


def early_samples(tracks, t0: float, duration: float, step: float, lead_in: float = 0.0) -> list:
    """The replayed samples (`window_samples`) of the tracks that are present during the first CLEAR_SECONDS.

    Parameters
    ----------
    tracks : sequence of Track
        Recorded tracks (recording clock).
    t0, duration, step, lead_in : float
        As for `window_samples`.

    Returns
    -------
    list of tuple
        (track id, relative times, positions) of every track present at some time in [0, CLEAR_SECONDS].
    """
    out = []
    for tr in tracks:
        t, p, _ = window_samples(tr.times, tr.positions, t0, duration, step, lead_in)
        if len(t) and t[0] <= CLEAR_SECONDS and t[-1] >= 0.0:
            out.append((tr.pid, t, p))
    return out


def early_segments(samples) -> tuple:
    """The segments (`polyline_segments`) of every one of `samples` (`early_samples`) during [0, CLEAR_SECONDS]:
    computed once per window, for every start `closest_to_start` checks."""
    return polyline_segments([clipped_polyline(t, p, 0.0, CLEAR_SECONDS) for _, t, p in samples])


def closest_to_start(start, segments) -> float:
    """The smallest distance of the people of a window (their `early_segments`) from the start during
    [0, CLEAR_SECONDS], m (inf for none)."""
    return distance_to_segments(start, segments)
