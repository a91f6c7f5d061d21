"""The metrics of the robot's own path over a logged episode (`safeplan.metrics`): its length, its jerk and the
time it first reaches the goal.
"""
from __future__ import annotations

import math

import numpy as np

from .metrics_proximity import first_time_within, robot_positions_at

#: Metres added to the goal tolerance when scoring a log: the simulator ends an episode where the chord between
#: two logged states crosses the tolerance circle, and the arc there may lie outside it by up to its sagitta
#: (under 0.5 mm at the default limits).
GOAL_SLACK = 1e-3

def path_length(times, controls) -> float:
    """Exact arc length (m): sum_j v_j (t_{j+1} - t_j)."""
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    return float(np.sum(controls[:, 0] * np.diff(np.asarray(times, dtype=float))))


def jerk(positions, h: float) -> float:
    """Mean magnitude (m/s^3) of the third finite difference of positions (K, 2) sampled every h seconds."""
    p = np.asarray(positions, dtype=float)
    if len(p) < 4:
        return 0.0
    j = (p[3:] - 3 * p[2:-1] + 3 * p[1:-2] - p[:-3]) / h ** 3
    return float(np.mean(np.hypot(j[:, 0], j[:, 1])))


def resampled_positions(times, states, controls, h: float) -> np.ndarray:
    """Exact robot positions every h seconds on [t0, T] (the last sample at or before T)."""
    times = np.asarray(times, dtype=float)
    n = math.floor((times[-1] - times[0]) / h + 1e-9)
    return robot_positions_at(times, states, controls, times[0] + h * np.arange(n + 1))


def goal_time(times, states, controls, goal, tolerance: float):
    """The first time (s) the robot centre is within `tolerance` of `goal` (continuous, on the chords), or None."""
    times = np.asarray(times, dtype=float)
    g = np.asarray(goal, dtype=float)
    return first_time_within(times, states, controls, times, np.repeat(g[None, :], len(times), axis=0),
                             tolerance + GOAL_SLACK)
