"""The spline planner's candidate families and score: cruising splines (end at v_max, then straight on), the rest
of the previous plan, and clearance costs that let the robot take the way between people."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point

from reach import Occupancy
from safeplan import DubinsCar, SplinePlanner
from safeplan.metrics import GOAL_SLACK
from safeplan.planners.spline_cruise import cruise_waypoints
from safeplan.planners.spline_memory import PreviousPlan

CAR = DubinsCar(v_max=1.0, omega_max=1.1, radius=0.2)


@pytest.fixture(scope="module")
def fine():
    """A planner sampling its plans every 10 ms (dense enough for finite differences)."""
    return SplinePlanner(CAR, horizon=3.0, dt=0.01)


@pytest.fixture(scope="module")
def planner():
    return SplinePlanner(CAR, goal_tolerance=0.3)


def standing(center, radius, t_end=60.0) -> Occupancy:
    """A person standing still: the same disk from 0 to t_end s."""
    disk = Point(*center).buffer(radius, 64)
    return Occupancy([0.0, t_end], [disk, disk])


def test_warp_matches_its_end_conditions():
    """p(0) = 0, p(1) = 1, p'(0) = c3 and p'(1) = e3 for any c3, e3 (the cubic's four conditions)."""
    c3 = np.array([[0.0], [0.7], [1.4]])
    e3 = np.array([[0.0], [1.1], [0.5]])
    p, dp = SplinePlanner._warp(np.array([[0.0, 1.0]]), c3, e3)
    np.testing.assert_allclose(p, [[0, 1]] * 3, atol=1e-12)
    np.testing.assert_allclose(dp[:, 0], c3[:, 0])
    np.testing.assert_allclose(dp[:, 1], e3[:, 0])


def test_cruising_candidates_end_at_full_speed_and_drive_straight_on(fine):
    """By finite differences of the sampled positions: speed v_max at the start and at t_f, speed and turn rate
    within the limits throughout (to 1 % and 5 %: the planner checks them at 21 samples per spline), and after t_f a straight line along the waypoint heading at v_max."""
    v = CAR.v_max
    wps = cruise_waypoints(fine.horizon, v)
    coef, f = fine.coefficients(wps, v)
    ve = np.full(len(wps), v)
    dur = fine.durations(coef, f, v, v_end=ve)
    ok = np.isfinite(dur)
    assert ok.sum() > 0.3 * len(wps)
    assert len(fine.cruise_waypoints) >= ok.sum()      # kept: those feasible from some start speed
    pos = fine.positions(tuple(c[ok] for c in coef), f[ok], v, dur[ok], ve[ok])
    dt = fine.dt
    vel = np.diff(pos, axis=1) / dt                               # (K, N, 2), mid-step velocities
    speed = np.hypot(vel[..., 0], vel[..., 1])
    assert speed.max() <= v * 1.01       # limits hold at the 21 feasibility samples; tracking clips in between
    np.testing.assert_allclose(speed[:, 0], v, rtol=2e-2)
    heading = np.unwrap(np.arctan2(vel[..., 1], vel[..., 0]), axis=1)
    omega = np.diff(heading, axis=1) / dt
    assert np.abs(omega).max() <= CAR.omega_max * 1.05
    t_mid = (np.arange(pos.shape[1] - 1) + 0.5) * dt
    for k in range(0, len(pos), 37):
        after = t_mid > dur[ok][k] + dt
        if not after.any():
            continue
        np.testing.assert_allclose(speed[k, after], v, rtol=1e-6)
        th = wps[ok][k, 2]
        np.testing.assert_allclose(vel[k, after], np.repeat([[v * math.cos(th), v * math.sin(th)]], after.sum(),
                                                             axis=0), atol=1e-6)


def test_previous_plan_shifted_is_its_rest_then_straight_on():
    """A straight plan along x at 1 m/s from t = 0 to 3 s: at t0 = 0.5 the rest is x = t, and past its end it goes
    on at its last speed; None when the robot is off the plan or the new start lies outside it."""
    memo = PreviousPlan(tolerance=0.05)
    times = np.linspace(0.0, 3.0, 31)
    memo.remember(times, np.column_stack([times, np.zeros(31), np.zeros(31), np.ones(31)]))
    new = np.linspace(0.5, 3.5, 31)
    rest = memo.shifted([0.5, 0.0, 0.0, 1.0], new)
    np.testing.assert_allclose(rest, np.column_stack([new, np.zeros(31)]), atol=1e-12)
    assert memo.shifted([0.5, 0.2, 0.0, 1.0], new) is None
    assert memo.shifted([4.0, 0.0, 0.0, 1.0], new + 3.5) is None
    memo.clear()
    assert memo.shifted([0.5, 0.0, 0.0, 1.0], new) is None


def drive(planner, start, goal, humans, tolerance=0.3, duration=15.0, replan=0.5):
    """A closed loop against fixed occupancies: plan, execute the plan's first `replan` seconds (its exact rollout),
    repeat. Returns the executed states (K, 4), the plans and the time the robot centre came within `tolerance`
    of the goal (None if never)."""
    planner.reset()
    state = np.asarray(start, dtype=float)
    t, states, plans = 0.0, [state], []
    steps = round(replan / planner.dt)
    while t < duration:
        plan = planner.plan(state, goal, humans=humans, t0=t)
        plans.append(plan)
        for k in range(1, steps + 1):
            states.append(np.asarray(plan.states[k], dtype=float))
            if math.hypot(*(states[-1][:2] - goal)) <= tolerance + 1e-9:
                return np.array(states), plans, t + k * planner.dt
        state, t = states[-1], t + replan
    return np.array(states), plans, None


def test_takes_the_gap_between_two_people(planner):
    """Two people stand 1.6 m apart across the straight way to the goal 6 m ahead (a 1 m gap between their
    sets for a 0.4 m robot); going around either of them is about 1.5 m longer. The robot passes through the gap,
    never closer to either set than its radius, and arrives within 0.6 s of the straight-line time."""
    goal = np.array([6.0, 0.0])
    humans = [standing((3.0, 0.8), 0.3), standing((3.0, -0.8), 0.3)]
    states, plans, arrived = drive(planner, [0.0, 0.0, 0.0, 0.0], goal, humans)
    assert arrived is not None
    assert arrived <= (6.0 - 0.3) / CAR.v_max + 0.6
    at_gap = np.interp(3.0, states[:, 0], states[:, 1])
    assert abs(at_gap) < 0.5 - CAR.radius + 1e-9
    for h in humans:
        d = np.array([h.sets[0].distance(Point(x, y)) for x, y in states[:, :2]])
        assert d.min() >= CAR.radius - 1e-6
    assert all(p.status.value in ("ok", "fallback") for p in plans)


def test_free_space_runs_at_full_speed(planner):
    """No people: 5.7 m from rest along the heading takes (5.7 - 0.3) / v_max plus v_max / (2 a) = 0.25 s (getting
    to v_max at the arc candidates' a = 2 m/s^2) plus at most 0.05 s."""
    _, _, arrived = drive(planner, [0.0, 0.0, 0.0, 0.0], np.array([5.7, 0.0]), [])
    assert arrived is not None
    assert 5.4 - GOAL_SLACK - 1e-6 <= arrived <= 5.4 + CAR.v_max / (2 * 2.0) + 0.05


@settings(max_examples=12, deadline=None)
@given(x=st.floats(1.0, 3.0), y=st.floats(-1.2, 1.2), r=st.floats(0.2, 0.8), v0=st.floats(0.0, 1.0))
def test_a_verified_plan_never_enters_a_set(planner, x, y, r, v0):
    """A person's set standing in front of the robot: a plan reported ok or fallback keeps the robot disk out of
    it at every sample (exact shapely distances), and a plan that cannot says so in its status."""
    if math.hypot(x, y) <= r + CAR.radius + 0.05:
        return
    occ = standing((x, y), r)
    plan = planner.plan([0.0, 0.0, 0.0, v0], [5.0, 0.0], humans=[occ], t0=0.0)
    if plan.status.value in ("ok", "fallback"):
        d = np.array([occ.sets[0].distance(Point(px, py)) for px, py in np.asarray(plan.states)[:, :2]])
        assert d.min() >= CAR.radius - 1e-6
    else:
        assert plan.status.value in ("evasive", "braking", "infeasible", "escape", "goal_blocked")
