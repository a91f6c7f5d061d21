"""The shared parts of every planner (safeplan.plan): the exact safety check against a brute-force check, the
braking plan against its closed form, the status semantics of the `Planner` template, time beyond a
prediction's range."""
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, box

from reach import Occupancy
from safeplan import DubinsCar, Plan, PlanStatus
from safeplan.plan import (Attempt, Planner, braking_controls, braking_plan, check_trajectory, make_problem,
                           set_at)

ROBOT = DubinsCar()


def brute_clearance(problem, times, controls, step=0.0005):
    """Min over times every 0.5 ms of (distance from the exact robot centre to each set at that time) - radius."""
    car = ROBOT
    ts = np.arange(times[0], times[-1], step)
    k = np.clip(np.searchsorted(times, ts, side="right") - 1, 0, len(controls) - 1)
    knots = car.rollout(problem.state[:3], controls, np.diff(times))
    pts = np.array([car.step(knots[i], controls[i], t - times[i])[:2] for i, t in zip(k, ts)])
    out = np.inf
    if not problem.obstacle_union.is_empty:
        out = min(out, float(np.min(shapely.distance(problem.obstacle_union, shapely.points(pts)))))
    for occ in problem.humans:
        d = [shapely.distance(set_at(occ, t), Point(p)) for t, p in zip(ts, pts)]
        out = min(out, float(np.min(d)))
    return out - car.radius


@pytest.mark.parametrize("seed", range(4))
def test_exact_check_agrees_with_brute_force(seed):
    rng = np.random.default_rng(seed)
    obstacles = [box(x, y, x + 0.5, y + 0.3) for x, y in rng.uniform(-0.5, 2.0, (3, 2))]
    occ = Occupancy.from_disks(np.arange(0, 3.01, 0.1), np.column_stack([np.linspace(2, 0, 31),
                                                                          rng.uniform(-1, 1) + np.zeros(31)]), 0.3)
    problem = make_problem(ROBOT, [0, 0, rng.uniform(-1, 1), 0.3], (3, 0), [], [occ], 0.0)
    problem_o = make_problem(ROBOT, [0, 0, rng.uniform(-1, 1), 0.3], (3, 0), obstacles, [], 0.0)
    times = np.arange(0, 2.51, 0.25)
    controls = np.column_stack([rng.uniform(0.2, 0.6, 10), rng.uniform(-1.1, 1.1, 10)])
    for prob in (problem, problem_o):
        report = check_trajectory(ROBOT, prob, times, controls)
        brute = brute_clearance(prob, times, controls)
        # the brute force stops at -radius once the centre is inside a set; the check goes on to the depth
        clearance = max(report.clearance, -ROBOT.radius)
        # never more optimistic than the truth; at most a few mm (chord sagitta) pessimistic for obstacles.
        # For the moving set the check uses the union of neighbouring slices (Occupancy.at): more pessimistic.
        assert clearance <= brute + 1e-9
        slack = 5e-3 if prob is problem_o else 0.06 + 5e-3
        assert clearance >= brute - slack, (report.clearance, brute)


def test_a_thin_wall_crossed_between_plan_samples_is_caught():
    wall = box(0.49, -1.0, 0.51, 1.0)  # 2 cm thick; the plan samples at 0.0 and 1.2 m straddle it
    problem = make_problem(ROBOT, [0, 0, 0, 0.6], (3, 0), [wall], [], 0.0)
    times = np.array([0.0, 2.0, 4.0])
    report = check_trajectory(ROBOT, problem, times, [[0.6, 0.0], [0.6, 0.0]])
    assert not report.collision_free and report.clearance < -0.19
    assert report.worst_set == "static obstacles"
    assert abs(report.worst_time - 0.5 / 0.6) < 0.05


def test_between_output_times_the_union_of_neighbours_applies():
    """Standing next to where a set will be at t = 1 s is already flagged during (0, 1) s (Occupancy.at's union)."""
    occ = Occupancy([0.0, 1.0], [Point(1.0, -1.0).buffer(0.2), Point(1.0, 1.0).buffer(0.2)])
    times = np.linspace(0, 3, 4)
    far = make_problem(ROBOT, [0, 0, 0, 0.0], (3, 0), [], [occ], 0.0)
    assert check_trajectory(ROBOT, far, times, [[0.0, 0.0]] * 3).collision_free
    near = make_problem(ROBOT, [1.0, 0.75, 0.0, 0.0], (3, 0), [], [occ], 0.0)
    report = check_trajectory(ROBOT, near, times, [[0.0, 0.0]] * 3)
    assert report.clearance == pytest.approx(0.25 - 0.2 - 0.2, abs=1e-3)  # the disk overlaps the set by 0.15 m
    assert report.worst_time < 1.0


def test_last_set_is_held_and_first_set_is_used_before_the_range():
    occ = Occupancy([1.0, 2.0], [Point(0, 0).buffer(0.1), Point(0, 0).buffer(0.5)])
    assert set_at(occ, 0.0).equals(occ.sets[0])
    assert set_at(occ, 9.0).equals(occ.sets[-1])
    problem = make_problem(ROBOT, [0.75, 0, 0, 0.0], (3, 0), [], [occ], 0.0)
    before = check_trajectory(ROBOT, problem, np.linspace(0, 1, 3), [[0.0, 0.0]] * 2)
    assert before.clearance == pytest.approx(0.75 - 0.1 - 0.2, abs=1e-3)  # the first set before its range
    after = check_trajectory(ROBOT, problem, np.linspace(2, 5, 4), [[0.0, 0.0]] * 3)
    assert after.clearance == pytest.approx(0.75 - 0.5 - 0.2, abs=1e-3)  # the held (largest) set
    assert after.worst_time > 2.0


@pytest.mark.parametrize("speed, decel", [(0.6, 1.0), (0.3, 2.0), (0.0, 1.0), (0.5, math.inf)])
def test_braking_matches_the_closed_form(speed, decel):
    times = np.arange(0, 2.01, 0.1)
    controls = braking_controls(speed, times, decel)
    assert np.all(controls[:, 1] == 0) and np.all(controls[:, 0] >= 0)
    states = ROBOT.rollout([0, 0, 0], controls, np.diff(times))
    stop = 0.0 if math.isinf(decel) else speed / decel
    tc = np.minimum(times, stop)
    expected = speed * tc - 0.5 * (0 if math.isinf(decel) else decel) * tc ** 2
    np.testing.assert_allclose(states[:, 0], expected, atol=1e-12)
    np.testing.assert_allclose(states[:, 1], 0.0, atol=1e-15)
    assert controls[-1, 0] == 0.0


def test_braking_plan_status_follows_its_own_check():
    times = np.arange(0, 2.01, 0.1)
    free = make_problem(ROBOT, [0, 0, 0, 0.6], (3, 0), [], [], 0.0)
    plan = braking_plan(ROBOT, free, times, 1.0, "because", 0.0)
    assert plan.status == PlanStatus.BRAKING and plan.safe and not plan.ok
    assert plan.message.startswith("because; braking along the heading is collision-free")
    blocked = make_problem(ROBOT, [0, 0, 0, 0.6], (3, 0), [box(0.3, -1, 0.5, 1)], [], 0.0)
    plan = braking_plan(ROBOT, blocked, times, 1.0, "because", 0.0)
    assert plan.status == PlanStatus.INFEASIBLE and not plan.safe


class StraightLine(Planner):
    """A user planner: drive straight at a fixed speed; `fail_first` makes its first attempt give up."""

    name = "straight"

    def __init__(self, speed=0.4, fail_first=False):
        self.robot, self.horizon, self.dt, self.speed, self.fail_first = ROBOT, 2.0, 0.1, speed, fail_first

    def _attempt_names(self, problem):
        return ("first", "second")

    def _attempt(self, problem, times, name, context):
        if name == "first" and self.fail_first:
            return Attempt(None, 3, "gave up")
        return Attempt(np.tile([self.speed, 0.0], (len(times) - 1, 1)), 1, f"{name} ok")


def test_a_user_planner_gets_the_same_status_semantics():
    plan = StraightLine().plan([0, 0, 0, 0.0], (3, 0))
    assert isinstance(plan, Plan) and plan.status == PlanStatus.OK and plan.ok
    assert plan.horizon == pytest.approx(2.0) and plan.states[-1, 0] == pytest.approx(0.8)
    plan = StraightLine(fail_first=True).plan([0, 0, 0, 0.0], (3, 0))
    assert plan.status == PlanStatus.FALLBACK and plan.ok and plan.iterations == 4
    assert "first: gave up" in plan.message
    # a wall straight ahead: both attempts fail the exact check, braking (safe here) is returned
    plan = StraightLine(speed=0.6).plan([0, 0, 0, 0.0], (3, 0), obstacles=[box(0.8, -1, 1.0, 1)])
    assert plan.status == PlanStatus.BRAKING and plan.safe and not plan.ok
    assert "failed the exact check" in plan.message
