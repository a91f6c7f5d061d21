"""Both planners through the one interface: goal reaching, limits, start state, walls, moving and nonconvex sets,
warm-started receding horizon, impossible situations and bad input.

Safety is always judged by an independent check: the executed trajectory sampled every 5 ms (`Plan.state_at`)
against the analytic motion of the people (or the obstacle polygons) with shapely, not by the planners' own
clearance figures.
"""
import math

import numpy as np
import pytest
import shapely
from scipy.interpolate import BSpline
from shapely.geometry import MultiPolygon, Point, Polygon, box

from reach import Occupancy
from safeplan import DubinsCar, NLPPlanner, Plan, PlanStatus, SplinePlanner
from safeplan.errors import PlannerError, SafeplanError

ROBOT = DubinsCar()
PERIOD = 0.5  # s executed between replans


@pytest.fixture(scope="module")
def nlp():
    return NLPPlanner(ROBOT)


@pytest.fixture(scope="module")
def spline():
    return SplinePlanner(ROBOT)


@pytest.fixture(params=["nlp", "spline"])
def planner(request, nlp, spline):
    p = nlp if request.param == "nlp" else spline
    p.reset()
    return p


# -- helpers ------------------------------------------------------------------------------------------------

def walking_disk(start, velocity, radius, t0=0.0, duration=6.0, step=0.1):
    """Occupancy of a disk moving at constant velocity from `start` at time t0 (an analytic prediction)."""
    times = t0 + np.arange(0.0, duration + 1e-9, step)
    centers = np.asarray(start, float) + np.outer(times - t0, velocity)
    return Occupancy.from_disks(times, centers, radius)


def executed(plan: Plan, t1: float, step: float = 0.005):
    """Times and exact positions of the robot executing `plan` from its start until t1 (s)."""
    ts = np.arange(plan.times[0], min(t1, plan.times[-1]) + 1e-12, step)
    return ts, np.array([plan.state_at(t)[:2] for t in ts])


def run(planner, start, goal, obstacles=(), people=None, steps=30, tol=0.3):
    """Receding horizon: plan, execute PERIOD seconds exactly, repeat. people(t) -> list of Occupancy.

    Returns the plans and the executed (times, positions) of every period."""
    state = np.asarray(start, float)
    t, plans, segments = 0.0, [], []
    for _ in range(steps):
        plan = planner.plan(state, goal, obstacles, people(t) if people else (), t0=t)
        plans.append(plan)
        segments.append(executed(plan, t + PERIOD))
        t += PERIOD
        state = np.r_[plan.state_at(t), plan.control_at(t - 1e-9)[0]]
        if np.hypot(*(state[:2] - goal)) < tol:
            break
    return plans, segments, state


def min_gap_to_disk(segments, center_at, radius):
    """Smallest distance (m) between the robot disk and a disk moving as center_at(t), over executed segments."""
    gaps = [np.min(np.hypot(*(pos - center_at(ts)).T)) for ts, pos in segments]
    return min(gaps) - radius - ROBOT.radius


def min_gap_to_geometry(segments, geom):
    pts = np.vstack([pos for _, pos in segments])
    return float(np.min(shapely.distance(geom, shapely.points(pts)))) - ROBOT.radius


# -- free space, limits, start ----------------------------------------------------------------------------

def test_reaches_a_goal_in_free_space(planner):
    goal = np.array([2.5, 1.0])
    plans, segments, state = run(planner, [0, 0, 0, 0], goal)
    assert np.hypot(*(state[:2] - goal)) < 0.3, f"ended at {state}"
    assert all(p.ok for p in plans), [(p.status, p.message) for p in plans if not p.ok]
    assert len(plans) * PERIOD <= 10.0  # 2.7 m at 0.6 m/s: well under 10 s


def test_controls_and_states_respect_the_limits_and_the_dynamics(planner):
    state = np.array([0.0, 0.0, 0.0, 0.5])
    plan = planner.plan(state, (-1.0, 1.5))  # behind and to the left: a sharp turn
    assert plan.ok, plan.message
    v, w = plan.controls.T
    assert np.all(v >= 0) and np.all(v <= ROBOT.v_max + 1e-12)
    assert np.all(np.abs(w) <= ROBOT.omega_max + 1e-12)
    # states are the exact rollout of the controls (independent integration with DubinsCar)
    np.testing.assert_allclose(plan.states[:, :3], ROBOT.rollout(state[:3], plan.controls, np.diff(plan.times)),
                               atol=1e-9)
    np.testing.assert_allclose(plan.states[1:, 3], v)
    assert np.all(plan.states[:, 3] <= ROBOT.v_max + 1e-12)


def test_nlp_spline_respects_the_limits_between_samples(nlp):
    nlp.reset()
    state = np.array([0.0, 0.0, 0.0, 0.5])
    plan = nlp.plan(state, (-1.0, 1.5))
    assert plan.ok, plan.message
    pts, knots = plan.diagnostics["control_points"], plan.diagnostics["knots"]
    curve = BSpline(knots, pts, 3)
    # speed at every instant: by the derivative control points (convex hull) and densely
    deriv = nlp.basis.derivative_points() @ pts
    assert np.max(np.hypot(*deriv.T)) <= ROBOT.v_max * (1 + 1e-6)
    t = np.linspace(0, nlp.horizon, 3001)
    vel, acc = curve(t, 1), curve(t, 2)
    assert np.max(np.hypot(*vel.T)) <= ROBOT.v_max * (1 + 1e-6)
    # division-free turn-rate bound at every sample (relaxed below the creep speed, see the NLP docstring)
    ts = nlp.sample_times
    v_s, a_s = curve(ts, 1), curve(ts, 2)
    cross = v_s[:, 0] * a_s[:, 1] - v_s[:, 1] * a_s[:, 0]
    speed2 = np.sum(v_s ** 2, axis=1)
    assert np.all(np.abs(cross) <= ROBOT.omega_max * (speed2 + nlp.creep_speed ** 2) * (1 + 1e-3) + 1e-6)
    # heading change between samples at most omega_max dt where the robot moves (finite differences)
    heading = np.unwrap(np.arctan2(v_s[:, 1], v_s[:, 0]))
    moving = np.sqrt(speed2[1:]) > 5 * nlp.creep_speed
    assert np.max(np.abs(np.diff(heading))[moving]) <= ROBOT.omega_max * nlp.dt * 1.05
    # the turn rate from the derivatives matches the finite difference of the heading along the curve
    dense_heading = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    omega = (vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / np.sum(vel ** 2, axis=1)
    fd = np.gradient(dense_heading, t)
    np.testing.assert_allclose(omega[5:-5], fd[5:-5], atol=2e-2)


@pytest.mark.parametrize("speed", [0.0, 0.35, 0.6])
def test_plans_start_exactly_at_the_given_state(planner, speed):
    state = np.array([1.0, -0.5, 2.0, speed])
    plan = planner.plan(state, (-1.0, 1.0), t0=7.25)
    assert plan.ok, plan.message
    assert plan.times[0] == 7.25
    np.testing.assert_array_equal(plan.states[0], state)
    np.testing.assert_allclose(plan.times, 7.25 + planner.dt * np.arange(len(plan.times)), atol=1e-12)
    path = plan.diagnostics["spline_positions"]
    np.testing.assert_allclose(path[0], state[:2], atol=1e-12)
    if isinstance(planner, NLPPlanner):  # the B-spline starts at the state's velocity
        curve = BSpline(plan.diagnostics["knots"], plan.diagnostics["control_points"], 3)
        np.testing.assert_allclose(curve(0.0), state[:2], atol=1e-12)
        np.testing.assert_allclose(curve(0.0, 1), speed * np.array([math.cos(2.0), math.sin(2.0)]), atol=1e-9)
    else:  # the spline leaves along the heading at the state's speed (finite difference of its first sample)
        step = path[1] - path[0]
        if speed > 0:
            assert abs(math.remainder(math.atan2(step[1], step[0]) - 2.0, 2 * math.pi)) < 0.06
        assert abs(np.hypot(*step) / planner.dt - speed) < 0.15


@pytest.mark.parametrize("goal", [(5.0, 0.0), (5.0, 0.5), (100.0, 0.0)])
def test_a_goal_behind_the_robot_in_free_space_gets_an_ok_plan(planner, goal):
    """Issue 16: from (3, 0) heading west at 0.3 m/s, goals to the east. The plan turns toward the goal (on the
    spot once stopped) and ends closer to it than the start and than braking (which drifts 0.045 m west)."""
    state = np.array([3.0, 0.0, math.pi, 0.3])
    plan = planner.plan(state, goal)
    assert plan.ok, plan.message
    start_gap = math.hypot(goal[0] - 3.0, goal[1])
    end_gap = math.hypot(*(plan.states[-1, :2] - goal))
    assert end_gap < start_gap - 0.1, (end_gap, start_gap)
    assert abs(math.remainder(plan.states[-1, 2] - math.atan2(goal[1] - plan.states[-1, 1],
                                                               goal[0] - plan.states[-1, 0]), 2 * math.pi)) < 1.0
    ts, pos = executed(plan, plan.times[-1])
    np.testing.assert_allclose(pos[0], state[:2])


def test_a_goal_behind_the_robot_is_reached_in_the_receding_horizon(planner):
    goal = np.array([5.0, 0.0])
    plans, _, state = run(planner, [3.0, 0.0, math.pi, 0.3], goal, steps=24)
    assert np.hypot(*(state[:2] - goal)) < 0.3, f"ended at {state}"
    assert all(p.ok for p in plans), [(p.status, p.message) for p in plans if not p.ok]


def test_without_the_turn_attempt_the_nlp_cannot_follow_a_goal_behind():
    """The failure of issue 16, kept as a regression guard of the attempt that fixes it: the spline leaves along
    the heading, so alone it either does not converge (braking) or turns around through the creep speed, which
    the car (v >= 0, |omega| <= omega_max) cannot follow: its executed path departs from the spline by more
    than 0.3 m. With the turn attempt the executed path is the planned one."""
    state, goal = [3.0, 0.0, math.pi, 0.3], (5.0, 0.0)
    alone = NLPPlanner(ROBOT, turn_first=False, evasive=False).plan(state, goal)
    assert (alone.status == PlanStatus.BRAKING and "IPOPT did not converge" in alone.message
            or alone.diagnostics["tracking_error"] > 0.3), (alone.status, alone.message)
    turned = NLPPlanner(ROBOT, evasive=False).plan(state, goal)
    assert turned.ok and turned.diagnostics["attempt"] == "turn"
    assert turned.diagnostics["tracking_error"] < 0.05


# -- walls, moving and nonconvex sets -----------------------------------------------------------------------

def test_passes_through_a_gap_in_a_wall(planner):
    wall = [box(1.5, -3.0, 1.8, 0.5), box(1.5, 1.5, 1.8, 4.0)]  # the gap y in [0.5, 1.5] is off the straight line
    goal = np.array([3.5, 0.0])
    plans, segments, state = run(planner, [0, 0, 0, 0], goal, obstacles=wall, steps=40)
    assert np.hypot(*(state[:2] - goal)) < 0.3, f"ended at {state}"
    assert min_gap_to_geometry(segments, shapely.union_all(wall)) >= 0.0
    assert all(p.safe for p in plans)


def test_waits_or_detours_for_a_person_crossing_the_path(planner):
    """A person (radius 0.3 m) walks across the straight path at 0.8 m/s, reaching it when the robot would."""
    center = lambda t: np.column_stack([np.full_like(t, 1.5), -2.0 + 0.8 * t])  # noqa: E731
    people = lambda t0: [walking_disk(center(np.array([t0]))[0], (0.0, 0.8), 0.3, t0=t0)]  # noqa: E731
    goal = np.array([3.0, 0.0])
    plans, segments, state = run(planner, [0, 0, 0, 0.3], goal, people=people, steps=30)
    assert np.hypot(*(state[:2] - goal)) < 0.3
    assert min_gap_to_disk(segments, center, 0.3) >= 0.0
    assert all(p.ok for p in plans), [(p.status, p.message) for p in plans if not p.ok]
    # the straight line at the robot's speed would have hit the person: the robot did wait or detour
    ts, pos = np.concatenate([s[0] for s in segments]), np.vstack([s[1] for s in segments])
    crossing = np.argmin(np.abs(ts - 2.5))
    assert np.hypot(*(pos[crossing] - center(np.array([2.5]))[0])) > 0.5


def test_goes_around_a_u_shaped_obstacle(planner):
    cup = Polygon([(1.0, -1.0), (2.2, -1.0), (2.2, 1.0), (1.0, 1.0), (1.0, 0.7), (1.9, 0.7), (1.9, -0.7),
                   (1.0, -0.7)])  # a U whose mouth (x = 1, |y| < 0.7) faces the robot: a dead end
    assert not cup.convex_hull.equals(cup)
    goal = np.array([3.2, 0.0])
    plans, segments, state = run(planner, [-0.5, 0, 0, 0], goal, obstacles=[cup], steps=50)
    assert min_gap_to_geometry(segments, cup) >= 0.0
    assert all(p.safe for p in plans)
    assert np.hypot(*(state[:2] - goal)) < 0.3, f"ended at {state} ({plans[-1].status}: {plans[-1].message})"


def test_waits_for_a_two_part_set_to_open(planner):
    """Two disks straight ahead with a gap narrower than the robot that opens at 0.3 m/s: wait, then pass."""
    def parts(t):
        half = 0.45 + 0.15 * np.minimum(t, 4.0)
        return np.array([[1.6, half], [1.6, -half]])

    def people(t0):
        times = t0 + np.arange(0, 6.01, 0.1)
        sets = [MultiPolygon([Point(c).buffer(0.3, quad_segs=16) for c in parts(t)]) for t in times]
        return [Occupancy(times, sets)]

    assert parts(0.0)[0, 1] - parts(0.0)[1, 1] - 0.6 < 2 * ROBOT.radius  # closed at first
    goal = np.array([3.2, 0.0])
    plans, segments, state = run(planner, [0, 0, 0, 0.2], goal, people=people, steps=40)
    for i in range(2):
        assert min_gap_to_disk(segments, lambda ts: np.array([parts(t)[i] for t in ts]), 0.3 - 1e-3) >= 0.0
    assert all(p.safe for p in plans)
    assert np.hypot(*(state[:2] - goal)) < 0.3, f"ended at {state}"
    ts, pos = np.concatenate([s[0] for s in segments]), np.vstack([s[1] for s in segments])
    crossed = ts[np.argmax(pos[:, 0] > 1.6)]
    gap = parts(crossed)[0, 1] - parts(crossed)[1, 1] - 0.6
    assert gap > 2 * ROBOT.radius  # it passed between the parts only once they were far enough apart


# -- receding horizon, warm start ------------------------------------------------------------------------------

def test_warm_receding_horizon_never_fails_where_a_cold_solve_succeeds(planner):
    """30 replans among two walking people and a box; every step is also solved by a fresh planner."""
    fresh = NLPPlanner(ROBOT) if isinstance(planner, NLPPlanner) else SplinePlanner(ROBOT)
    obstacles = [box(1.8, 1.0, 2.4, 1.6)]
    goal = np.array([4.0, 0.5])

    def people(t0):
        return [walking_disk(np.array([3.5, -0.8]) + t0 * np.array([-0.35, 0.1]), (-0.35, 0.1), 0.3, t0=t0),
                walking_disk(np.array([1.0, 2.5]) + t0 * np.array([0.1, -0.4]), (0.1, -0.4), 0.3, t0=t0)]

    state, failures = np.array([0.0, 0.0, 0.0, 0.0]), []
    for k in range(30):
        t = 0.3 * k
        plan = planner.plan(state, goal, obstacles, people(t), t0=t)
        fresh.reset()
        cold = fresh.plan(state, goal, obstacles, people(t), t0=t)
        if cold.ok and not plan.ok:
            failures.append((k, plan.status, plan.message))
        assert plan.safe or not cold.safe
        state = np.r_[plan.state_at(t + 0.3), plan.control_at(t + 0.3 - 1e-9)[0]]
        if np.hypot(*(state[:2] - goal)) < 0.3:
            break
    assert not failures, failures
    if isinstance(planner, NLPPlanner):
        assert plan.diagnostics["attempt"] in ("warm", "cold")


def test_cold_attempts_do_not_depend_on_history(nlp):
    """After earlier calls (cached grids), a cold solve gives exactly what a fresh planner gives: so a failed
    warm start falls back to precisely the cold solve, and warm can never fail where cold succeeds."""
    nlp.reset()
    obstacles = [box(1.8, 1.0, 2.4, 1.6), box(0.5, -1.5, 1.0, -0.8)]
    goal = np.array([4.0, 0.5])
    state = np.array([0.0, 0.0, 0.0, 0.0])
    for k in range(6):
        plan = nlp.plan(state, goal, obstacles, [walking_disk((3, -1), (-0.2, 0.3), 0.3, t0=0.5 * k)], t0=0.5 * k)
        state = np.r_[plan.state_at(0.5 * (k + 1)), plan.control_at(0.5 * (k + 1) - 1e-9)[0]]
    query = (state, goal, obstacles, [walking_disk((3, -1), (-0.2, 0.3), 0.3, t0=3.0)], 3.0)
    nlp._warm = None  # keep the caches, drop the warm start
    again = nlp.plan(*query)
    fresh = NLPPlanner(ROBOT).plan(*query)
    assert again.diagnostics["attempt"] == fresh.diagnostics["attempt"] == "cold"
    np.testing.assert_array_equal(again.controls, fresh.controls)


# -- impossible situations ------------------------------------------------------------------------------

def test_robot_already_inside_a_person_set(planner):
    """Inside a standing set no plan is collision-free: the planner returns the exit plan (status escape, never
    ok, not safe); without the evasive fallback it brakes (status infeasible)."""
    occ = walking_disk((0.1, 0.0), (0.0, 0.0), 0.5)
    plan = planner.plan([0, 0, 0, 0.3], (3, 0), humans=[occ])
    assert plan.status == PlanStatus.ESCAPE and not plan.ok and not plan.safe
    assert "already overlaps human 0" in plan.message
    assert plan.clearance < 0
    # out of the standing set (0.5 m + the robot's 0.2 m from its centre) by the horizon's end
    assert math.hypot(plan.states[-1, 0] - 0.1, plan.states[-1, 1]) >= 0.7 - 1e-3  # the polygon is inscribed
    plain = type(planner)(ROBOT, evasive=False)
    brake = plain.plan([0, 0, 0, 0.3], (3, 0), humans=[occ])
    assert brake.status == PlanStatus.INFEASIBLE and not brake.safe
    np.testing.assert_allclose(brake.controls[:, 1], 0.0)  # the braking plan
    assert brake.controls[-1, 0] == 0.0


def test_robot_already_inside_an_obstacle(planner):
    plan = planner.plan([0, 0, 0, 0.0], (3, 0), obstacles=[box(-0.1, -0.1, 0.1, 0.1)])
    assert plan.status == PlanStatus.INFEASIBLE and not plan.ok
    assert "static obstacle" in plan.message


def test_goal_inside_an_obstacle(planner):
    plan = planner.plan([0, 0, 0, 0.4], (3, 0), obstacles=[box(2.5, -0.5, 3.5, 0.5)])
    assert plan.status == PlanStatus.GOAL_BLOCKED and not plan.ok
    assert "goal (3.000, 0.000)" in plan.message and "cannot stand there" in plan.message
    assert plan.safe  # braking in front of the box is safe
    assert plan.states[-1, 0] < 2.5 - ROBOT.radius


def test_unavoidable_collision_is_never_an_ok_plan(planner):
    """A set closing in on the robot from all sides: whatever comes back, an ok plan must really be safe."""
    times = np.arange(0, 6.01, 0.1)
    ring = [Point(0, 0).buffer(3.0).difference(Point(0, 0).buffer(max(0.05, 2.0 - 1.2 * t))) for t in times]
    plan = planner.plan([0, 0, 0, 0.5], (4, 0), humans=[Occupancy(times, ring)])
    assert not plan.ok and not plan.safe and plan.status in (PlanStatus.INFEASIBLE, PlanStatus.EVASIVE)
    assert "NOT collision-free" in plan.message
    # the evasive plan keeps at least the clearance of braking (and here gains some: the ring closes on the start)
    braking = type(planner)(ROBOT, evasive=False).plan([0, 0, 0, 0.5], (4, 0), humans=[Occupancy(times, ring)])
    assert braking.status == PlanStatus.INFEASIBLE
    assert plan.clearance >= braking.clearance


def test_ok_plans_are_collision_free_by_an_independent_check(planner):
    rng = np.random.default_rng(7)
    for trial in range(4):
        obstacles = [box(x, y, x + 0.4, y + 0.4) for x, y in rng.uniform(0.5, 2.5, (4, 2))]
        occ = walking_disk(rng.uniform(1, 3, 2), rng.uniform(-0.5, 0.5, 2), 0.3)
        planner.reset()
        plan = planner.plan([0, 0, 0, 0.3], (3.5, 1.5), obstacles, [occ])
        if not plan.ok:
            continue
        ts, pos = executed(plan, plan.times[-1])
        assert min_gap_to_geometry([(ts, pos)], shapely.union_all(obstacles)) >= 0.0
        cx, cy = [g.centroid.x for g in occ.sets], [g.centroid.y for g in occ.sets]

        def center(t):  # the disk's analytic straight-line motion (its centroids are on it)
            return np.column_stack([np.interp(t, occ.times, cx), np.interp(t, occ.times, cy)])

        assert min_gap_to_disk([(ts, pos)], center, 0.3 - 1e-3) >= -1e-9, trial


def test_a_prediction_shorter_than_the_horizon_holds_its_last_set(planner, monkeypatch):
    """With beyond_prediction "hold", the prediction ending at t = 1 s with a set right on the robot's path at
    1.2 m is held afterwards. (Extended, this set jumps 6 m toward the robot per second and covers its start.)"""
    monkeypatch.setattr(planner, "beyond_prediction", "hold")
    occ = Occupancy([0.0, 1.0], [Point(5, 5).buffer(0.2), box(1.0, -1.5, 1.4, 1.5)])
    plan = planner.plan([0, 0, 0, 0.6], (3, 0), humans=[occ])
    ts, pos = executed(plan, plan.times[-1])
    assert plan.safe
    assert np.max(pos[:, 0]) < 1.0 - ROBOT.radius + 1e-9  # it never enters the held set


def test_solver_exceptions_become_a_non_ok_plan(nlp, monkeypatch):
    nlp.reset()

    def boom(**kwargs):
        raise RuntimeError("simulated CasADi failure")

    for solver in nlp._solvers.values():
        monkeypatch.setattr(solver, "solve", boom)
    plan = nlp.plan([0, 0, 0, 0.3], (2, 0))
    # nothing threatens: the evasive fallback drives toward the goal (clearance enough, progress) instead of
    # braking; either way not ok, verified collision-free, and the message names the failure
    assert not plan.ok and plan.status in (PlanStatus.EVASIVE, PlanStatus.BRAKING) and plan.collision_free
    assert "RuntimeError: simulated CasADi failure" in plan.message


def test_ipopt_prints_nothing(nlp, capfd):
    nlp.reset()
    nlp.plan([0, 0, 0, 0.3], (2, 1), obstacles=[box(1, -0.2, 1.3, 0.2)])
    out, err = capfd.readouterr()
    assert out == "" and err == ""


# -- bad input ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("state, goal, obstacles, humans, t0, match", [
    ([0, float("nan"), 0, 0], (1, 1), (), (), 0.0, "state"),
    ([0, 0, 0], (1, 1), (), (), 0.0, "state"),
    ([0, 0, 0, 0.8], (1, 1), (), (), 0.0, "speed"),
    ([0, 0, 0, 0], (1, float("inf")), (), (), 0.0, "goal"),
    ([0, 0, 0, 0], (1, 1), [Polygon()], (), 0.0, "obstacle 0 is an empty polygon"),
    ([0, 0, 0, 0], (1, 1), [box(0, 0, 1, 1), Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])], (), 0.0,
     "obstacle 1 is not a valid polygon"),
    ([0, 0, 0, 0], (1, 1), [Point(0, 0)], (), 0.0, "obstacle 0 must be a shapely Polygon"),
    ([0, 0, 0, 0], (1, 1), (), ["not an occupancy"], 0.0, "human 0 must be a reach.Occupancy"),
    ([0, 0, 0, 0], (1, 1), (), (), float("nan"), "t0"),
])
def test_bad_input_raises_a_planner_error(planner, state, goal, obstacles, humans, t0, match):
    with pytest.raises(PlannerError, match=match):
        planner.plan(state, goal, obstacles, humans, t0)


@pytest.mark.parametrize("cls", [NLPPlanner, SplinePlanner])
@pytest.mark.parametrize("kwargs, match", [({"horizon": -1.0}, "horizon"), ({"dt": 0.0}, "dt"),
                                           ({"horizon": 3.05}, "multiple"), ({"human_speed": -1}, "human_speed"),
                                           ({"robot": "car"}, "robot")])
def test_bad_planner_settings_raise(cls, kwargs, match):
    with pytest.raises(SafeplanError, match=match):
        cls(**kwargs)


def test_plan_summary_and_lookups(planner):
    plan = planner.plan([0, 0, 0, 0.2], (1.5, 0.5))
    d = plan.to_dict()
    assert d["status"] == "ok" and len(d["times"]) == len(plan.times)
    np.testing.assert_allclose(plan.state_at(plan.times[3]), plan.states[3, :3], atol=1e-12)
    np.testing.assert_array_equal(plan.control_at(plan.times[3] + 1e-6), plan.controls[3])
    assert plan.solve_time > 0 and plan.iterations > 0
    assert str(plan.status) == "ok"
