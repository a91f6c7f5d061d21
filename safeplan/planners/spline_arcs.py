"""Arc candidates of the spline planner: two circular arcs at a constant speed, exact Dubins motions.

The robot sets its speed and turn rate directly (`DubinsCar`), so the quickest way past a person or toward a
goal off the heading is to turn at a constant rate and then go on at another one (a turn-then-straight path when
the second rate is 0), the speed going from the current one to the candidate's at a bounded rate (2 m/s^2 by
default, the planner's `arc_accel`: the plan stays continuous in speed to within 0.1 m/s per 0.1 s step). Splines pinned to the start speed and to zero or full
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


def arc_positions(controls, v0: float, accel: float, dt: float, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame positions of the arc candidates at the plan times (start at the origin, heading 0).

    Step k (k = 0 .. n_steps - 1) holds the speed min(v, v0 + accel (k + 1/2) dt) (or max(v, v0 - ...) when
    slowing down: the speed changes from the current one at `accel`) and the turn rate omega1 while
    (k + 1/2) dt < tau, omega2 after; each step is integrated exactly (one circular arc).

    Parameters
    ----------
    controls : numpy.ndarray of float, shape (M, 4)
        (v, omega1, tau, omega2) rows, from `arc_controls`.
    v0 : float
        The current speed (m/s).
    accel : float
        How fast the speed goes from v0 to each candidate's speed (m/s^2), positive (inf: at once).
    dt : float
        The plan step (s).
    n_steps : int
        Steps N.

    Returns
    -------
    positions : numpy.ndarray of float, shape (M, N+1, 2)
        The positions (m).
    end_heading : numpy.ndarray of float, shape (M,)
        The heading after the last step (rad, relative to the start heading).
    """
    v, w1, tau, w2 = (controls[:, k] for k in range(4))
    m = len(controls)
    out = np.zeros((m, n_steps + 1, 2))
    x, y, th = np.zeros(m), np.zeros(m), np.zeros(m)
    for k in range(n_steps):
        mid = (k + 0.5) * dt
        speed = np.where(v >= v0, np.minimum(v, v0 + accel * mid), np.maximum(v, v0 - accel * mid))
        x, y, th = _arc(x, y, th, speed, np.where(mid < tau, w1, w2), dt)
        out[:, k + 1, 0], out[:, k + 1, 1] = x, y
    return out, th
