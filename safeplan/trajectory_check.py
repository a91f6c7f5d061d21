"""The exact safety check of a trajectory: the minimum distance between the robot disk along the continuous
Dubins arcs of piecewise-constant controls and every set at its time (`check_trajectory` -> `SafetyReport`),
computed with shapely."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .problem import Problem
from .robot import DubinsCar, states_along


@dataclass(frozen=True)
class SafetyReport:
    """Result of `check_trajectory`: clearances in metres, the time (s) of the smallest one."""

    clearance: float
    human_clearance: tuple
    obstacle_clearance: float
    worst_time: float
    worst_set: str

    @property
    def collision_free(self) -> bool:
        """Whether the clearance is at least 0 m (the robot disk never overlaps a set at its time)."""
        return self.clearance >= 0.0


def _signed_window_distance(geom: BaseGeometry, chords, mids) -> np.ndarray:
    """Distance (m) from each chord (a LineString) to geom; minus the depth of the chord midpoint when they meet."""
    d = shapely.distance(geom, chords)
    hit = d <= 0
    if np.any(hit):
        d = d.copy()
        d[hit] = -shapely.distance(geom.boundary, mids[hit])
    return d


def check_trajectory(robot: DubinsCar, problem: Problem, times, controls, spacing: float = 0.02) -> SafetyReport:
    """Exact clearance of the robot disk along the trajectory of piecewise-constant `controls` from problem.state.

    times (N+1,) absolute s, controls (N, 2). The trajectory is resampled densely (steps of at most `spacing`
    metres, and at every plan and occupancy output time), so every dense window lies inside one plan step
    and one occupancy interval. Over each window the robot's centre stays within `sagitta` of the chord
    joining its ends (exact arc geometry), and the set that applies over the whole window is the one
    `Occupancy.at` gives strictly inside it (the union of the two neighbours). The clearance of a window is
    shapely's exact distance from the chord to that set minus the sagitta and the robot radius, so a
    non-negative clearance proves the disk never overlaps a set at its time.
    """
    times = np.asarray(times, dtype=float)
    controls = np.asarray(controls, dtype=float)
    steps = np.diff(times)
    lengths = controls[:, 0] * steps
    pieces = np.maximum(1, np.ceil(lengths / spacing).astype(int))
    # dense times: every step cut into `pieces` equal parts, plus every occupancy output time inside
    owner = np.repeat(np.arange(len(steps)), pieces)
    frac = (np.arange(len(owner)) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / np.repeat(pieces, pieces)
    dense = np.concatenate([times[owner] + frac * steps[owner], [times[-1]]])
    extra = [h.times[(h.times > times[0]) & (h.times < times[-1])] for h in problem.humans]
    if extra:
        dense = np.unique(np.concatenate([dense] + extra))
    k = np.clip(np.searchsorted(times, dense, side="right") - 1, 0, len(steps) - 1)
    pose = states_along(problem.state[:3], controls, steps, dense - times[k], k)
    a, b = pose[:-1, :2], pose[1:, :2]
    win_k = k[:-1]
    dur = np.diff(dense)
    arc = controls[win_k, 0] * dur
    turn = np.abs(controls[win_k, 1] * dur)
    sagitta = np.where(turn > 1e-12, arc * 2 * np.sin(turn / 4) ** 2 / np.maximum(turn, 1e-12), 0.0)
    chords = shapely.linestrings(np.stack([a, b], axis=1))
    mids = shapely.points((a + b) / 2)
    mid_t = (dense[:-1] + dense[1:]) / 2
    r = robot.radius

    def clearance_of(values):
        c = values - sagitta - r
        j = int(np.argmin(c))
        return float(c[j]), float(mid_t[j])

    results = []  # (clearance, time, name)
    if not problem.obstacle_union.is_empty:
        c, t = clearance_of(_signed_window_distance(problem.obstacle_union, chords, mids))
        results.append((c, t, "static obstacles"))
    human_clear = []
    for i, occ in enumerate(problem.humans):
        # window j lies in output interval [times[key-1], times[key]] (or before / after the range); there
        # Occupancy.at is the union of the two neighbouring sets, and the distance to a union is the smaller
        # of the two distances (no union needs to be computed)
        key = np.where(mid_t <= occ.t_start, 0,
                       np.where(mid_t >= occ.t_end, len(occ.times), np.searchsorted(occ.times, mid_t)))
        dist = np.full(len(mid_t), np.inf)
        for group in np.unique(key):
            sel = key == group
            neighbours = {min(max(int(group) - 1, 0), len(occ.times) - 1), min(int(group), len(occ.times) - 1)}
            for j in neighbours:
                geom = occ.sets[j]
                if not geom.is_empty:
                    dist[sel] = np.minimum(dist[sel], _signed_window_distance(geom, chords[sel], mids[sel]))
        c, t = clearance_of(dist)
        human_clear.append(c)
        results.append((c, t, f"human {i}"))
    obstacle_clear = results[0][0] if not problem.obstacle_union.is_empty else math.inf
    if not results:
        return SafetyReport(math.inf, (), math.inf, float(times[0]), "")
    worst = min(results, key=lambda x: x[0])
    return SafetyReport(worst[0], tuple(human_clear), obstacle_clear, worst[1], worst[2])
