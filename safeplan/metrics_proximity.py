"""Continuous-time distances between the robot and a person over a logged episode (`safeplan.metrics`).

The robot's centre follows exact Dubins arcs between the logged times (control held over each interval); a
person's centre is linear between their knots. On every interval between consecutive robot or person knots the
relative motion of the robot's chord and the person is linear, so the minimum distance, the first time within a
distance and the time spent within it are exact on the chords; the robot's distance from its chord is at most
the arc's sagitta (`relative_motion` returns it; `min_distance` and `first_time_within` subtract it).
"""
from __future__ import annotations

import math

import numpy as np

from .robot import arc_displacement


def robot_positions_at(times, states, controls, query) -> np.ndarray:
    """Exact robot positions (Q, 2) at `query` times from a log (times (M,), states (M, >=3), controls (M-1, 2))."""
    times = np.asarray(times, dtype=float)
    states = np.asarray(states, dtype=float)
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    q = np.clip(np.asarray(query, dtype=float).reshape(-1), times[0], times[-1])
    if len(controls) == 0:
        return np.repeat(states[:1, :2], len(q), axis=0)
    j = np.clip(np.searchsorted(times, q, side="right") - 1, 0, len(controls) - 1)
    dx, dy, _ = arc_displacement(states[j, 2], controls[j, 0], controls[j, 1], q - times[j])
    return np.column_stack([states[j, 0] + dx, states[j, 1] + dy])


def _interp(times, values, query):
    return np.stack([np.interp(query, times, values[:, k]) for k in range(values.shape[1])], axis=-1)


def relative_motion(times, states, controls, human_times, human_positions, human_active=None, t_end=None):
    """The robot-minus-person relative position on every interval of the merged knot grid within [t0, t_end].

    Returns (grid (G,), rel (G, 2) = r - h at the grid, sagitta (G-1,), present (G-1,) bool: the person is there
    over the whole interval). Between grid points both the robot's chord and the person move linearly.
    """
    times = np.asarray(times, dtype=float)
    t0 = times[0]
    t1 = times[-1] if t_end is None else min(float(t_end), times[-1])
    ht = np.asarray(human_times, dtype=float)
    hp = np.asarray(human_positions, dtype=float)
    grid = np.unique(np.concatenate([times[(times >= t0) & (times <= t1)], ht[(ht > t0) & (ht < t1)], [t0, t1]]))
    r = robot_positions_at(times, states, controls, grid)
    h = _interp(ht, hp, grid)
    rel = r - h
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    if len(grid) > 1 and len(controls):
        mid = (grid[:-1] + grid[1:]) / 2
        j = np.clip(np.searchsorted(times, mid, side="right") - 1, 0, len(controls) - 1)
        dur = np.diff(grid)
        arc = controls[j, 0] * dur
        turn = np.abs(controls[j, 1] * dur)
        sag = np.where(turn > 1e-12, arc * 2 * np.sin(turn / 4) ** 2 / np.maximum(turn, 1e-12), 0.0)
    else:
        sag = np.zeros(max(len(grid) - 1, 0))
    if human_active is None:
        present = np.ones(max(len(grid) - 1, 0), dtype=bool)
    else:
        act = np.asarray(human_active, dtype=float)
        a = np.interp(grid, ht, act) >= 1.0 - 1e-9
        present = a[:-1] & a[1:]
    return grid, rel, sag, present


def _present_at(t: float, human_times, human_active) -> bool:
    """Whether the person is present at time t (s) (always, when there is no presence record)."""
    if human_active is None:
        return True
    return bool(np.interp(t, np.asarray(human_times, dtype=float), np.asarray(human_active, dtype=float))
                >= 1.0 - 1e-9)


def _segment_min(p, q):
    """Minimum over tau in [0, 1] of |p + tau (q - p)| for rows p, q (N, 2): (distance (N,), tau (N,))."""
    d = q - p
    dd = np.einsum("ij,ij->i", d, d)
    tau = np.where(dd > 0, np.clip(-np.einsum("ij,ij->i", p, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0), 0.0)
    closest = p + tau[:, None] * d
    return np.hypot(closest[:, 0], closest[:, 1]), tau


def min_distance(times, states, controls, human_times, human_positions, human_active=None, t_end=None):
    """(distance, time): the continuous-time minimum of the centre-to-centre distance (m) minus the sagitta
    bound, and when it happens; (inf, nan) if the person is never present."""
    grid, rel, sag, present = relative_motion(times, states, controls, human_times, human_positions,
                                              human_active, t_end)
    if len(grid) < 2:  # a log of one time (an episode that ended at its start): the distance then
        if len(grid) == 1 and _present_at(grid[0], human_times, human_active):
            return float(np.hypot(*rel[0])), float(grid[0])
        return math.inf, math.nan
    dist, tau = _segment_min(rel[:-1], rel[1:])
    dist = np.where(present, dist - sag, np.inf)
    if not np.any(np.isfinite(dist)):
        return math.inf, math.nan
    k = int(np.argmin(dist))
    return float(max(dist[k], 0.0)), float(grid[k] + tau[k] * (grid[k + 1] - grid[k]))


def first_time_within(times, states, controls, human_times, human_positions, distance: float,
                      human_active=None, t_end=None):
    """The first time (s) the centre-to-centre distance drops below `distance` (continuous), or None."""
    grid, rel, sag, present = relative_motion(times, states, controls, human_times, human_positions,
                                              human_active, t_end)
    if len(grid) < 2:  # a log of one time (an episode that ended at its start): within then, or never
        if len(grid) == 1 and _present_at(grid[0], human_times, human_active) and np.hypot(*rel[0]) < distance:
            return float(grid[0])
        return None
    dist, _ = _segment_min(rel[:-1], rel[1:])
    hit = np.flatnonzero(present & (dist - sag < distance))
    if len(hit) == 0:
        return None
    k = int(hit[0])
    p, d = rel[k], rel[k + 1] - rel[k]
    a, b, c = d @ d, 2 * p @ d, p @ p - (distance + sag[k]) ** 2
    if c <= 0 or a <= 0:
        tau = 0.0
    else:
        disc = max(b * b - 4 * a * c, 0.0)
        tau = min(max((-b - math.sqrt(disc)) / (2 * a), 0.0), 1.0)
    return float(grid[k] + tau * (grid[k + 1] - grid[k]))


def time_within(times, states, controls, human_times, human_positions, distance: float, human_active=None,
                t_end=None) -> float:
    """Total time (s) with the centre-to-centre distance below `distance`, exact per linear interval."""
    grid, rel, _, present = relative_motion(times, states, controls, human_times, human_positions,
                                            human_active, t_end)
    if len(grid) < 2 or distance <= 0:
        return 0.0
    p = rel[:-1]
    d = rel[1:] - rel[:-1]
    a = np.einsum("ij,ij->i", d, d)
    b = 2 * np.einsum("ij,ij->i", p, d)
    c = np.einsum("ij,ij->i", p, p) - distance ** 2
    frac = np.zeros(len(p))
    flat = a <= 1e-18
    frac[flat] = (c[flat] < 0).astype(float)
    disc = b * b - 4 * a * c
    ok = ~flat & (disc > 0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    lo = np.clip((-b - sq) / np.where(ok, 2 * a, 1.0), 0.0, 1.0)
    hi = np.clip((-b + sq) / np.where(ok, 2 * a, 1.0), 0.0, 1.0)
    frac[ok] = (hi - lo)[ok]
    return float(np.sum(frac * np.diff(grid) * present))
