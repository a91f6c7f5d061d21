"""DubinsCar: exact integration of piecewise-constant controls, checked against closed-form circles and an ODE
solver, and input validation."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from safeplan import DubinsCar
from safeplan.errors import PlannerError, SafeplanError
from safeplan.robot import arc_displacement, states_along, wrap_angle


def circle_endpoint(state, v, omega, duration):
    """End pose on the circle of radius v / omega around the centre of rotation (independent formula)."""
    x, y, th = state
    rad = v / omega
    cx, cy = x - rad * math.sin(th), y + rad * math.cos(th)
    th1 = th + omega * duration
    return np.array([cx + rad * math.sin(th1), cy - rad * math.cos(th1), th1])


def test_defaults_follow_the_design():
    car = DubinsCar()
    assert (car.v_max, car.omega_max, car.radius, car.dt) == (0.6, 1.1, 0.2, 0.05)


@pytest.mark.parametrize("v, omega, duration", [(0.6, 1.1, 0.05), (0.3, -0.7, 1.3), (0.5, 1.1, 6.0),
                                                (0.01, 0.9, 2.0)])
def test_step_matches_the_circle(v, omega, duration):
    car = DubinsCar()
    start = np.array([0.3, -1.2, 0.4])
    end = car.step(start, (v, omega), duration)
    np.testing.assert_allclose(end, circle_endpoint(start, v, omega, duration), atol=1e-12)


def test_straight_line_and_its_limit():
    car = DubinsCar()
    start = np.array([1.0, 2.0, 0.7])
    end = car.step(start, (0.5, 0.0), 2.0)
    np.testing.assert_allclose(end, [1.0 + math.cos(0.7), 2.0 + math.sin(0.7), 0.7], atol=1e-14)
    # a tiny turn rate must give (almost) the same straight line, without cancellation error
    near = car.step(start, (0.5, 1e-12), 2.0)
    np.testing.assert_allclose(near, end, atol=1e-11)
    # and agree with the circle formula where that formula is still accurate
    small = car.step(start, (0.5, 1e-3), 2.0)
    np.testing.assert_allclose(small, circle_endpoint(start, 0.5, 1e-3, 2.0), atol=1e-9)


def test_rollout_matches_an_ode_solver():
    car = DubinsCar()
    rng = np.random.default_rng(3)
    controls = np.column_stack([rng.uniform(0, car.v_max, 12), rng.uniform(-car.omega_max, car.omega_max, 12)])
    steps = rng.uniform(0.05, 0.4, 12)
    start = np.array([0.0, 0.0, 1.0])
    states = car.rollout(start, controls, steps)
    x = start.copy()
    for k, (u, h) in enumerate(zip(controls, steps)):
        sol = solve_ivp(lambda t, z: [u[0] * math.cos(z[2]), u[0] * math.sin(z[2]), u[1]], (0, h), x,
                        rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
        np.testing.assert_allclose(states[k + 1], x, atol=1e-8)


@settings(max_examples=60, deadline=None)
@given(v=st.floats(0, 0.6), omega=st.floats(-1.1, 1.1), a=st.floats(0.0, 2.0), b=st.floats(0.0, 2.0),
       th=st.floats(-4, 4))
def test_holding_a_control_composes(v, omega, a, b, th):
    """Holding (v, omega) for a then b seconds lands where holding it for a + b does (the flow is a group)."""
    car = DubinsCar()
    start = np.array([0.5, -0.5, th])
    two = car.rollout(start, [(v, omega), (v, omega)], [a, b])[-1]
    one = car.rollout(start, [(v, omega)], [a + b])[-1]
    np.testing.assert_allclose(two, one, atol=1e-12)


def test_rollout_shape_default_dt_and_unwrapped_heading():
    car = DubinsCar()
    states = car.rollout([0, 0, 3.0], np.tile([0.2, 1.1], (40, 1)))
    assert states.shape == (41, 3)
    np.testing.assert_allclose(states[-1, 2], 3.0 + 40 * 1.1 * 0.05)  # heading keeps growing past pi
    assert np.all(np.diff(states[:, 2]) > 0)


def test_states_along_interpolates_exactly():
    car = DubinsCar()
    controls = np.array([[0.4, 0.5], [0.6, -1.0]])
    steps = np.array([0.5, 1.0])
    start = np.array([0.0, 0.0, 0.2])
    mid = states_along(start, controls, steps, [0.25, 0.6], [0, 1])
    knots = car.rollout(start, controls, steps)
    np.testing.assert_allclose(mid[0], car.step(start, controls[0], 0.25), atol=1e-14)
    np.testing.assert_allclose(mid[1], car.step(knots[1], controls[1], 0.6), atol=1e-14)


def test_arc_displacement_is_vectorised():
    dx, dy, dth = arc_displacement(np.zeros(3), np.array([0.5, 0.5, 0.0]), np.array([0.0, 1.0, 1.0]), 1.0)
    np.testing.assert_allclose(dx, [0.5, 0.5 * math.sin(1.0), 0.0], atol=1e-14)
    np.testing.assert_allclose(dy, [0.0, 0.5 * (1 - math.cos(1.0)), 0.0], atol=1e-14)
    np.testing.assert_allclose(dth, [0.0, 1.0, 1.0])


def test_wrap_angle_range():
    a = wrap_angle(np.linspace(-20, 20, 101))
    assert np.all(a >= -math.pi) and np.all(a < math.pi)
    np.testing.assert_allclose(np.cos(a), np.cos(np.linspace(-20, 20, 101)), atol=1e-12)


@pytest.mark.parametrize("kwargs, name", [({"v_max": -0.1}, "v_max"), ({"v_max": 0}, "v_max"),
                                          ({"omega_max": float("nan")}, "omega_max"), ({"radius": -0.2}, "radius"),
                                          ({"dt": 0.0}, "dt"), ({"v_max": "fast"}, "v_max"),
                                          ({"omega_max": float("inf")}, "omega_max")])
def test_bad_limits_raise_a_planner_error_naming_the_value(kwargs, name):
    with pytest.raises(PlannerError, match=name):
        DubinsCar(**kwargs)


def test_zero_radius_is_allowed():
    assert DubinsCar(radius=0.0).radius == 0.0


@pytest.mark.parametrize("state", [[0, 0], [0, float("nan"), 0], [0, 0, float("inf")], "abc", [[0, 0, 0]]])
def test_bad_states_raise(state):
    with pytest.raises(PlannerError, match="state"):
        DubinsCar().rollout(state, [[0.1, 0.0]])


@pytest.mark.parametrize("controls", [[[0.7, 0.0]], [[-0.1, 0.0]], [[0.3, 1.2]], [[0.3, float("nan")]],
                                      [[0.1, 0.1, 0.1]]])
def test_controls_outside_the_limits_raise(controls):
    with pytest.raises(PlannerError):
        DubinsCar().rollout([0, 0, 0], controls)


def test_planning_state_speed_is_checked():
    car = DubinsCar()
    assert car.check_state([0, 0, 0, 0.6], with_speed=True)[3] == 0.6
    with pytest.raises(PlannerError, match="speed"):
        car.check_state([0, 0, 0, 0.61], with_speed=True)
    with pytest.raises(SafeplanError):  # a ValueError subclass, as every safeplan input error
        car.check_state([0, 0, 0, -0.1], with_speed=True)


def test_clip_controls():
    car = DubinsCar()
    clipped = car.clip_controls([[1.0, 2.0], [-1.0, -2.0], [0.3, 0.1]])
    np.testing.assert_allclose(clipped, [[0.6, 1.1], [0.0, -1.1], [0.3, 0.1]])


def test_footprint_is_the_disk():
    disk = DubinsCar(radius=0.25).footprint(1.0, 2.0)
    assert abs(disk.area - math.pi * 0.25 ** 2) < 1e-3
    assert disk.centroid.distance(disk.centroid.__class__(1.0, 2.0)) < 1e-9
