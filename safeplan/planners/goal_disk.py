"""The goal disk of the spline planner: the closed loop ends once the robot centre is within `tolerance` of the
goal, so the spline planner's goal costs measure the distance to that disk and end at the first sample inside it,
and candidates that cross the disk at speed are offered beside the ones that stop on the goal
(`SplinePlanner(goal_tolerance=...)`)."""
from __future__ import annotations

import math

import numpy as np


def goal_waypoints(goal_local, reach: float, tolerance: float) -> np.ndarray:
    """The candidates' waypoints at the goal, in the robot's frame.

    The goal itself at 9 headings when it is within `reach` (and farther than 5 cm); with a positive `tolerance`
    also 0.5 m and 1 m beyond the goal along the line from the robot, at the heading of the arc through them and
    0.4 rad either side (splines that cross the goal disk at speed).

    Parameters
    ----------
    goal_local : array_like of float, shape (2,)
        The goal in the robot's frame (m).
    reach : float
        The farthest goal that gets candidates (m).
    tolerance : float
        The goal tolerance (m), >= 0.

    Returns
    -------
    numpy.ndarray of float, shape (K, 3)
        (x, y, heading) of each waypoint (m, m, rad); K = 0 when the goal is out of reach.
    """
    goal_local = np.asarray(goal_local, dtype=float)
    gap = float(np.hypot(*goal_local))
    if gap <= 0.05 or gap > reach:
        return np.zeros((0, 3))
    heads = np.linspace(-0.75 * math.pi, 0.75 * math.pi, 9)
    out = [np.column_stack([np.repeat(goal_local[None], len(heads), axis=0), heads])]
    if tolerance > 0:
        bearing = math.atan2(goal_local[1], goal_local[0])
        for beyond in (0.5, 1.0):
            p = goal_local * (1.0 + beyond / gap)
            out.append(np.array([[p[0], p[1], 2 * bearing + off] for off in (-0.4, 0.0, 0.4)]))
    return np.vstack(out)


def goal_gap(goal_distance, tolerance: float) -> np.ndarray:
    """The distances the goal costs count, from the candidates' goal distances at the plan times.

    Unchanged for tolerance 0; otherwise the distance to the goal disk (goal distance minus the tolerance,
    floored at 0), and zero from each candidate's first sample inside the disk on.

    Parameters
    ----------
    goal_distance : array_like of float, shape (C, N+1)
        Each candidate's distance to the goal (m) at the plan times.
    tolerance : float
        The goal tolerance (m), >= 0.

    Returns
    -------
    numpy.ndarray of float, shape (C, N+1)
        The distances (m).
    """
    if tolerance <= 0:
        return np.asarray(goal_distance, dtype=float)
    gap = np.maximum(np.asarray(goal_distance, dtype=float) - tolerance, 0.0)
    arrived = np.logical_or.accumulate(gap <= 0.0, axis=1)
    return np.where(arrived, 0.0, gap)
