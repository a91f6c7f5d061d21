"""Piecewise-constant Dubins controls that follow a planned path through its sample points.

Both planners plan a smooth curve (a B-spline, a cubic spline); the robot executes (v, omega) held over
each step. Step k is one circular arc from the current executed pose. Its end heading blends the planned
heading at the next sample with the heading of the arc that would end exactly on the next sample point:

    heading_end = (1 - gain) * planned_heading[k+1] + gain * (2 * bearing_to_next_point - heading_now)

gain = 1 reproduces the positions exactly but lets the heading error flip sign every step (it can grow
without bound once the turn rate saturates); gain = 0 follows the planned headings and lets the position
drift. In between, heading and position errors both decay (the heading error is multiplied by -gain each
step). The arc length makes the chord as long as the planned one. Turn rate and speed are clipped to the
robot's limits; the result is integrated exactly and is what `Plan.states` holds.
"""
from __future__ import annotations

import math

import numpy as np

from ..robot import DubinsCar


def path_headings(points, start_heading: float) -> np.ndarray:
    """Headings (N+1,) of a sampled path: the direction of travel through each sample (central chords; the first
    one is `start_heading`, where the path barely moves the previous heading is kept), unwrapped, radians."""
    pts = np.asarray(points, dtype=float)
    out = np.empty(len(pts))
    out[0] = start_heading
    for k in range(1, len(pts)):
        a, b = pts[k - 1], pts[min(k + 1, len(pts) - 1)]
        d = b - a
        if math.hypot(d[0], d[1]) < 1e-6:
            out[k] = out[k - 1]
        else:
            out[k] = out[k - 1] + math.remainder(math.atan2(d[1], d[0]) - out[k - 1], 2 * math.pi)
    return out


def controls_through(robot: DubinsCar, pose, points, dt: float, headings=None,
                     gain: float = 0.5) -> tuple[np.ndarray, float]:
    """Controls (N, 2) = (v, omega) from `pose` (x, y, heading) along points (N+1, 2) (points[0] is the start).

    `headings` (N+1,) are the planned headings at the samples (default: `path_headings`). Returns the controls
    and the largest distance (m) between the executed positions and the points. See the module docstring.
    """
    pts = np.asarray(points, dtype=float)
    n = len(pts) - 1
    planned = path_headings(pts, float(pose[2])) if headings is None else np.asarray(headings, dtype=float)
    out = np.zeros((n, 2))
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    max_turn = robot.omega_max * dt
    worst = 0.0
    for k in range(n):
        cx, cy = pts[k + 1, 0] - x, pts[k + 1, 1] - y
        chord = math.hypot(cx, cy)
        if chord < 1e-9:
            v, w = 0.0, 0.0
        else:
            rel_planned = math.remainder(planned[k + 1] - th, 2 * math.pi)
            rel_exact = 2 * math.remainder(math.atan2(cy, cx) - th, 2 * math.pi)
            turn = (1 - gain) * rel_planned + gain * rel_exact
            turn = min(max(turn, -max_turn), max_turn)
            half = turn / 2
            sinc = math.sin(half) / half if abs(half) > 1e-12 else 1.0
            along = cx * math.cos(th + half) + cy * math.sin(th + half)
            v = min(max(along, 0.0) / (sinc * dt), robot.v_max)
            w = turn / dt
        out[k] = v, w
        half = w * dt / 2
        sinc = math.sin(half) / half if abs(half) > 1e-12 else 1.0
        step = v * dt * sinc
        x += step * math.cos(th + half)
        y += step * math.sin(th + half)
        th += w * dt
        worst = max(worst, math.hypot(x - pts[k + 1, 0], y - pts[k + 1, 1]))
    return out, worst
