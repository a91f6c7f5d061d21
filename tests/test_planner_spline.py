"""The third-order splines of the spline planner: boundary conditions by finite differences, time scaling,
and the waypoint grid."""
import math

import numpy as np
import pytest

from safeplan import DubinsCar, SplinePlanner
from safeplan.planners.spline import waypoint_grid


@pytest.fixture(scope="module")
def planner():
    return SplinePlanner(DubinsCar())


def dense_path(planner, waypoints, v0, duration, n=4001):
    """Positions (M, n, 2) and times (M, n) of candidates sampled densely (independent of the planner's samples)."""
    coef, f = planner.coefficients(waypoints, v0)
    a1, b1, c1, a2, b2, c2 = (c[:, None] for c in coef)
    t = np.linspace(0, 1, n)[None, :] * duration[:, None]
    c3 = duration[:, None] * v0 / f[:, None]
    s = t / duration[:, None]
    p = ((c3 - 2) * s + (3 - 2 * c3)) * s * s + c3 * s
    x = ((a1 * p + b1) * p + c1) * p
    y = ((a2 * p + b2) * p + c2) * p
    return np.stack([x, y], axis=-1), t


@pytest.mark.parametrize("v0", [0.0, 0.3, 0.6])
def test_boundary_conditions_by_finite_differences(planner, v0):
    rng = np.random.default_rng(2)
    wps = np.column_stack([rng.uniform(0.3, 1.2, 6), rng.uniform(-0.8, 0.8, 6), rng.uniform(-1.0, 1.0, 6)])
    duration = np.full(6, 2.5)
    pos, t = dense_path(planner, wps, v0, duration)
    dt = t[:, 1] - t[:, 0]
    np.testing.assert_allclose(pos[:, 0], 0.0, atol=1e-12)                      # starts at the robot
    np.testing.assert_allclose(pos[:, -1], wps[:, :2], atol=1e-12)              # ends at the waypoint
    start_vel = (pos[:, 1] - pos[:, 0]) / dt[:, None]
    np.testing.assert_allclose(start_vel, np.column_stack([np.full(6, v0), np.zeros(6)]), atol=2e-3)
    end_vel = (pos[:, -1] - pos[:, -2]) / dt[:, None]
    np.testing.assert_allclose(np.hypot(*end_vel.T), 0.0, atol=2e-3)            # final speed 0
    end_dir = pos[:, -1] - pos[:, -60]                                          # arrives along the heading
    np.testing.assert_allclose(np.angle(np.exp(1j * (np.arctan2(end_dir[:, 1], end_dir[:, 0]) - wps[:, 2]))),
                               0.0, atol=0.02)


@pytest.mark.parametrize("v0", [0.0, 0.25, 0.6])
def test_shortest_durations_are_feasible_and_short(planner, v0):
    coef, f = planner.coefficients(planner.waypoints, v0)
    dur = planner.durations(coef, f, v0)
    ok = np.isfinite(dur)
    assert ok.sum() > 300
    assert np.all(dur[ok] >= planner.min_duration - 1e-12) and np.all(dur[ok] <= planner.horizon + 1e-12)
    idx = np.nonzero(ok)[0][::25]
    pos, t = dense_path(planner, planner.waypoints[idx], v0, dur[idx])
    vel = np.gradient(pos, axis=1) / (t[:, 1:2, None] - t[:, 0:1, None])
    speed = np.hypot(vel[..., 0], vel[..., 1])
    assert np.max(speed) <= planner.robot.v_max * 1.03  # 21 feasibility samples vs 4001 here
    heading = np.unwrap(np.arctan2(vel[..., 1], vel[..., 0]), axis=1)
    omega = np.gradient(heading, axis=1) / (t[:, 1:2] - t[:, 0:1])
    moving = speed > 0.05
    assert np.max(np.abs(omega[moving])) <= planner.robot.omega_max * 1.1
    # the bisection's answer is within its resolution of the shortest feasible duration: one resolution step
    # shorter is infeasible (speed and turn rate fall as the duration grows)
    step = (planner.horizon - planner.min_duration) / 2 ** 6
    longer_than_min = idx[dur[idx] > planner.min_duration + 1.5 * step]
    shorter = dur[longer_than_min] - step - 1e-9
    feasible_shorter = planner.feasible(tuple(c[longer_than_min] for c in coef), f[longer_than_min], v0, shorter)
    assert len(longer_than_min) > 5 and feasible_shorter.mean() < 0.1


def test_waypoint_grid_shape_and_arc_headings():
    wps = waypoint_grid(1.2, 4, 5, 3, max_bearing=math.pi / 2, heading_spread=0.5)
    assert wps.shape == (60, 3)
    bearing = np.arctan2(wps[:, 1], wps[:, 0])
    offsets = np.round(wps[:, 2] - 2 * bearing, 9)
    assert set(offsets) == {-0.5, 0.0, 0.5}
    assert np.isclose(np.max(np.hypot(wps[:, 0], wps[:, 1])), 1.2)


def test_candidate_count_is_about_five_thousand(planner):
    assert 4500 <= len(planner.waypoints) <= 5500
