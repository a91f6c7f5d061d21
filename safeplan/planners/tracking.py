"""Piecewise-constant Dubins controls that follow a planned path through its sample points.

Both planners plan a smooth curve (a B-spline, a cubic spline); the robot executes (v, omega) held over
each step. For each step this picks the circular arc that leaves the current pose tangentially and ends
on the next sample point (so positions are reproduced exactly while the limits allow), clipped to the
robot's limits, and integrates it exactly; the result is what `Plan.states` holds.
"""
from __future__ import annotations

import math

import numpy as np

from ..robot import DubinsCar


def controls_through(robot: DubinsCar, pose, points, dt: float) -> tuple[np.ndarray, float]:
    """Controls (N, 2) = (v, omega) from `pose` (x, y, heading) through points (N+1, 2) (points[0] is the start).

    Returns the controls and the largest distance (m) between the executed positions and the points.
    Step k chooses the arc from the current pose through points[k+1]: turn = 2 * (bearing - heading),
    length = chord * (turn / 2) / sin(turn / 2); the turn is clipped to omega_max * dt and the speed to
    [0, v_max] (the endpoint then lands as close as it can along the clipped arc).
    """
    pts = np.asarray(points, dtype=float)
    n = len(pts) - 1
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
            rel = math.remainder(math.atan2(cy, cx) - th, 2 * math.pi)
            turn = 2 * rel
            if abs(turn) <= max_turn:
                half = turn / 2
                length = chord * (half / math.sin(half) if abs(half) > 1e-12 else 1.0)
            else:
                turn = math.copysign(max_turn, turn)
                half = turn / 2
                along = cx * math.cos(th + half) + cy * math.sin(th + half)
                length = max(0.0, along) / (math.sin(half) / half)
            v = min(max(length / dt, 0.0), robot.v_max)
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
