"""Arc candidates of the spline planner: two circular arcs at a constant speed, exact Dubins motions.

The robot sets its speed and turn rate directly (`DubinsCar`: no acceleration limit), so the quickest way
past a person or toward a goal off the heading is to turn at a constant rate and then go on at another one
(a turn-then-straight path when the second rate is 0). Splines pinned to the start speed and to zero or full
speed at their waypoint bend more slowly than that; these candidates add the motions the robot can make at
full speed (and at half speed, for the tighter turns near people) to the sampled ones, scored and checked
like them.
"""
from __future__ import annotations

import numpy as np

#: bins of the arc family at full speed: first turn rates, switch times, second turn rates
ARC_BINS = (9, 12, 9)
#: bins of the arc family at half speed
SLOW_ARC_BINS = (9, 6, 5)


def arc_controls(v_max: float, omega_max: float, horizon: float, bins=ARC_BINS, speed_fraction: float = 1.0):
    """The (speed, first turn rate, switch time, second turn rate) of each arc candidate.

    Turn rates on a uniform grid over [-omega_max, omega_max], switch times uniform in (0, horizon].

    Parameters
    ----------
    v_max : float
        The robot's top speed (m/s).
    omega_max : float
        The robot's largest turn rate (rad/s).
    horizon : float
        The planning horizon (s).
    bins : tuple of int, optional
        (first turn rates, switch times, second turn rates), default `ARC_BINS`.
    speed_fraction : float, optional
        The candidates' speed as a fraction of v_max, default 1.

    Returns
    -------
    numpy.ndarray of float, shape (M, 4)
        Rows (v, omega1, tau, omega2) in m/s, rad/s, s, rad/s; M = the product of `bins`.
    """
    n1, nt, n2 = (int(b) for b in bins)
    w1 = np.linspace(-omega_max, omega_max, n1)
    taus = np.linspace(horizon / nt, horizon, nt)
    w2 = np.linspace(-omega_max, omega_max, n2)
    a, t, b = np.meshgrid(w1, taus, w2, indexing="ij")
    v = np.full(a.size, speed_fraction * v_max)
    return np.column_stack([v, a.ravel(), t.ravel(), b.ravel()])


def _arc(x, y, th, v, w, dt):
    """Pose after driving at speed v and turn rate w for dt (arrays broadcast), exactly."""
    small = np.abs(w) < 1e-9
    w_safe = np.where(small, 1.0, w)
    th1 = th + w * dt
    x1 = np.where(small, x + v * dt * np.cos(th), x + v / w_safe * (np.sin(th1) - np.sin(th)))
    y1 = np.where(small, y + v * dt * np.sin(th), y - v / w_safe * (np.cos(th1) - np.cos(th)))
    return x1, y1, th1


def arc_positions(controls, offsets) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame positions of the arc candidates at the plan offsets (start at the origin, heading 0).

    Parameters
    ----------
    controls : numpy.ndarray of float, shape (M, 4)
        (v, omega1, tau, omega2) rows, from `arc_controls`.
    offsets : numpy.ndarray of float, shape (N+1,)
        The plan offsets (s), from 0.

    Returns
    -------
    positions : numpy.ndarray of float, shape (M, N+1, 2)
        The positions (m).
    end_heading : numpy.ndarray of float, shape (M,)
        The heading at the last offset (rad, relative to the start heading).
    """
    v, w1, tau, w2 = (controls[:, k][:, None] for k in range(4))
    t = np.asarray(offsets, dtype=float)[None, :]
    first = np.minimum(t, tau)
    x, y, th = _arc(0.0, 0.0, 0.0, v, w1, first)
    x, y, th = _arc(x, y, th, v, w2, np.maximum(t - tau, 0.0))
    return np.stack([x, y], axis=-1), th[:, -1]
