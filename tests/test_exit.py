"""The exit mode of the evasive fallback (`EvasiveFallback.exit_plan`): a robot that already overlaps a person's
predicted set at the start leaves the sets instead of braking where it stands.

Every claim is judged by checks written here: the plan's states sampled every 10 ms with `Plan.state_at`, shapely
distances from those centres to the polygons (the sets in force between output times are both neighbours), or
the analytic disks the sets were made from, never the fallback's own figures.
"""
import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, box

from reach import Occupancy
from safeplan import DubinsCar, NLPPlanner, PlanStatus, SplinePlanner, simulate
from safeplan.plan import braking_plan, make_problem, set_at
from safeplan.planners.evasive import EvasiveFallback

ROBOT = DubinsCar()
HORIZON, DT = 3.0, 0.1
TIMES = DT * np.arange(int(HORIZON / DT) + 1)


def dense_centres(plan, step=0.01):
    """Times (M,) every `step` s over the plan (and at its own times) and the exact robot centres (M, 2) there."""
    ts = np.unique(np.concatenate([np.arange(plan.times[0], plan.times[-1], step), plan.times]))
    return ts, np.array([plan.state_at(t)[:2] for t in ts])


def sets_in_force(occ, t):
    """The prediction's sets that apply at time t (s): both neighbours between output times."""
    if t <= occ.times[0]:
        return [occ.sets[0]]
    if t >= occ.times[-1]:
        return [occ.sets[-1]]
    k = int(np.searchsorted(occ.times, t, side="right")) - 1
    return [occ.sets[k], occ.sets[k + 1]]


def dense_exit_time(plan, people, step=0.01) -> float:
    """Seconds after the plan's start from which the disk (centres every `step` s) stays clear of every set in
    force of every person; inf when it is inside one at the end."""
    ts, pos = dense_centres(plan, step)
    gap = np.full(len(ts), np.inf)
    for occ in people:
        for j, (t, p) in enumerate(zip(ts, shapely.points(pos))):
            for g in sets_in_force(occ, t):
                gap[j] = min(gap[j], float(shapely.distance(g, p)) - ROBOT.radius)
    inside = np.flatnonzero(gap < 0)
    if len(inside) == 0:
        return 0.0
    if inside[-1] == len(ts) - 1:
        return math.inf
    return float(ts[inside[-1] + 1] - ts[0])


def closes_in(plan, occ, imminent=0.5, at_rest=0.05) -> bool:
    """Whether the plan, at a plan time within `imminent` s, moves faster than `at_rest` and is closer to the
    centroid of the person's set then than its start is to the centroid of the set at its start time."""
    t0 = plan.times[0]
    d0 = Point(plan.states[0, :2]).distance(set_at(occ, t0).centroid)
    for k, t in enumerate(plan.times[1:], start=1):
        if t - t0 > imminent + 1e-9:
            break
        near = Point(plan.state_at(t)[:2]).distance(set_at(occ, t).centroid) < d0 - 1e-9
        if plan.controls[k - 1, 0] > at_rest and near:
            return True
    return False


def min_distance(geom, points) -> float:
    if geom.is_empty:
        return math.inf
    return float(np.min(shapely.distance(geom, shapely.points(points))))


def standing_disk(centre, radius):
    return Occupancy.from_disks(TIMES, np.tile(centre, (len(TIMES), 1)), radius)


# -- constructed cases ---------------------------------------------------------------------------------------------

def test_the_robot_leaves_a_standing_set_around_it_which_braking_never_leaves():
    """A standing disk of radius 0.4 m centred 0.1 m behind a robot at rest: braking stays inside for the whole
    horizon; driving straight ahead at v_max = 0.6 m/s is out once the centre is 0.4 + 0.2 m from the disk's
    centre, at t = 0.5 / 0.6 = 0.83 s, so the best exit is out by the first plan time after that (0.9 s)."""
    occ = standing_disk((-0.1, 0.0), 0.4)
    problem = make_problem(ROBOT, [0, 0, 0, 0.0], (4, 0), humans=[occ])
    plan = EvasiveFallback(ROBOT).exit_plan(problem, TIMES, "overlap", 0.0)
    brake = braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0)
    assert plan.status == PlanStatus.ESCAPE and not plan.ok and not plan.collision_free
    assert "human 0" in plan.message and "exit plan" in plan.message
    assert dense_exit_time(brake, [occ]) == math.inf
    out = dense_exit_time(plan, [occ])
    assert out <= 0.9 + 1e-9
    # after the exit the disk is out of the analytic disk for good
    ts, pos = dense_centres(plan)
    after = ts >= out
    assert np.all(np.hypot(pos[after, 0] + 0.1, pos[after, 1]) >= 0.6 - 1e-3)


def test_the_robot_leaves_a_growing_set_walking_at_it_sooner_than_braking():
    """A person's set 0.05 m from the robot centre, walking at it at 0.5 m/s and growing 0.2 m/s: the exit plan
    is out of the sets (every set in force, sampled every 10 ms) sooner than braking."""
    centres = np.column_stack([0.35 - 0.5 * TIMES, np.zeros_like(TIMES)])
    occ = Occupancy.from_disks(TIMES, centres, 0.3 + 0.2 * TIMES)
    problem = make_problem(ROBOT, [0, 0, math.pi / 2, 0.3], (4, 0), humans=[occ])
    plan = EvasiveFallback(ROBOT).exit_plan(problem, TIMES, "overlap", 0.0)
    brake = braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0)
    assert plan.status == PlanStatus.ESCAPE and not plan.collision_free
    assert dense_exit_time(plan, [occ]) < dense_exit_time(brake, [occ])
    assert plan.diagnostics["exit"]["overlapped"] == [0]


def test_the_exit_avoids_other_people_and_obstacles_that_block_the_way_away():
    """The overlapped set is behind the robot (away = straight ahead), another person stands ahead and a wall
    lies to the left: the exit never comes within the radius of either (10 ms samples)."""
    occ = standing_disk((-0.25, 0.0), 0.3)
    other = standing_disk((1.0, 0.0), 0.3)
    wall = box(-2.0, 0.45, 2.0, 0.8)
    problem = make_problem(ROBOT, [0, 0, 0, 0.0], (-3, -3), obstacles=[wall], humans=[occ, other])
    plan = EvasiveFallback(ROBOT).exit_plan(problem, TIMES, "overlap", 0.0)
    assert plan.status == PlanStatus.ESCAPE
    _, pos = dense_centres(plan)
    assert min_distance(wall, pos) >= ROBOT.radius - 1e-9
    assert min_distance(other.sets[0], pos) >= ROBOT.radius - 1e-9
    assert dense_exit_time(plan, [occ, other]) < math.inf


def test_braking_is_kept_when_the_set_moves_off_the_robot_first():
    """The set runs off ahead of a robot at rest at 1.5 m/s: standing still is out as soon as anything is (one plan
    step: the set's edge is 1 cm clear of the robot disk at t = 0.1 s), and nothing keeps more clearance right
    after, so braking (status infeasible) comes back."""
    centres = np.column_stack([0.36 + 1.5 * TIMES, np.zeros_like(TIMES)])
    occ = Occupancy.from_disks(TIMES, centres, 0.3)
    problem = make_problem(ROBOT, [0, 0, 0, 0.0], (4, 4), humans=[occ])
    plan = EvasiveFallback(ROBOT).exit_plan(problem, TIMES, "overlap", 0.0)
    brake = braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0)
    assert plan.status == PlanStatus.INFEASIBLE and not plan.collision_free
    np.testing.assert_allclose(plan.controls, brake.controls)
    assert "sooner than braking" in plan.message
    assert dense_exit_time(brake, [occ]) <= 0.1


def test_a_person_walking_at_a_robot_at_rest_is_not_driven_into():
    """A person's set (the robot disk inside it, 0.35 m from the person's body) walks at a robot at rest at 1.5 m/s:
    every motion that drives off at once brings the robot nearer the person's predicted centre within 0.5 s,
    so the chosen one stays at rest (braking, or turning on the spot first) and is at rest when the person's
    body (analytic, radius 0.2 m) reaches it; with passive safety off (imminent = 0) it drives off at once,
    nearer the person."""
    centres = np.column_stack([0.75 - 1.5 * TIMES, np.zeros_like(TIMES)])
    occ = Occupancy.from_disks(TIMES, centres, 0.7 + 0.3 * TIMES)
    problem = make_problem(ROBOT, [0, 0, 0.5, 0.0], (4, 0), humans=[occ])
    plan = EvasiveFallback(ROBOT).exit_plan(problem, TIMES, "overlap", 0.0)
    assert not closes_in(plan, occ)
    ts, pos = dense_centres(plan)
    body = np.hypot(pos[:, 0] - np.interp(ts, TIMES, centres[:, 0]), pos[:, 1]) - 0.2 - ROBOT.radius
    touch = ts[np.argmax(body < 0)]  # the person's body (radius 0.2 m) reaches the robot disk
    assert body.min() < 0 and plan.control_at(touch)[0] <= 0.05
    eager = EvasiveFallback(ROBOT, imminent=0.0).exit_plan(problem, TIMES, "overlap", 0.0)
    assert eager.status == PlanStatus.ESCAPE and closes_in(eager, occ)


def test_hemmed_in_by_obstacles_the_robot_stays_in_its_pocket():
    """A ring of static obstacles 0.05 m beyond the robot disk and a standing set overlapping it: whatever
    the choice (braking, or turning on the spot and creeping), the disk never enters the ring."""
    ring = Point(0, 0).buffer(0.6).difference(Point(0, 0).buffer(0.25))
    occ = standing_disk((0.1, 0.0), 0.2)
    problem = make_problem(ROBOT, [0, 0, 0, 0.0], (4, 0), obstacles=[ring], humans=[occ])
    plan = EvasiveFallback(ROBOT).exit_plan(problem, TIMES, "overlap", 0.0)
    assert plan.status in (PlanStatus.INFEASIBLE, PlanStatus.ESCAPE) and not plan.collision_free
    _, pos = dense_centres(plan)
    assert min_distance(ring, pos) >= ROBOT.radius - 1e-9


@pytest.mark.parametrize("kind", ["nlp", "spline"])
def test_both_planners_return_the_exit_plan_when_the_start_overlaps(kind):
    occ = standing_disk((-0.1, 0.0), 0.4)
    planner = NLPPlanner(ROBOT) if kind == "nlp" else SplinePlanner(ROBOT)
    plan = planner.plan([0, 0, 0, 0.0], (4, 0), humans=[occ])
    assert plan.status == PlanStatus.ESCAPE and not plan.collision_free and not plan.ok
    assert "already overlaps human 0's set" in plan.message
    assert dense_exit_time(plan, [occ]) <= 0.9 + 1e-9
    plain = NLPPlanner(ROBOT, evasive=False) if kind == "nlp" else SplinePlanner(ROBOT, evasive=False)
    assert plain.plan([0, 0, 0, 0.0], (4, 0), humans=[occ]).status == PlanStatus.INFEASIBLE


def test_a_start_inside_a_static_obstacle_still_brakes():
    occ = standing_disk((-0.1, 0.0), 0.4)
    plan = SplinePlanner(ROBOT).plan([0, 0, 0, 0.0], (4, 0), obstacles=[box(0.1, -1, 0.5, 1)], humans=[occ])
    assert plan.status == PlanStatus.INFEASIBLE
    assert "static obstacle" in plan.message


# -- the closed loop logs the status -------------------------------------------------------------------------------

class BigDiskPredictor:
    """Stand-in predictor: a disk of radius 1.3 m at the measured position (the closed loop cuts it to the reach
    disk r0 + v t, r0 = 0.15 m, and grows it by the person's radius 0.2 m)."""

    def __init__(self):
        self.last_timing = {"solve": 0.0}

    def predict(self, position, belief, times):
        return Occupancy.from_disks(times, np.repeat(np.asarray(position)[None], len(times), 0), 1.3)


def test_the_closed_loop_logs_the_escape_status():
    from safeplan import load_scenario
    from safeplan.scenario import scenario_from_dict
    d = load_scenario("misspecified_goal").to_dict()
    d["robot"]["start"] = [0.5, 0.0, 0.0]  # 0.1 m clear of the person's body, inside its set at t0 (0.35 m)
    d["run"]["duration"] = 1.0
    d["humans"] = [dict(d["humans"][0], start=[0.0, 0.0], behaviour={"kind": "goal", "goal": [0.0, 0.1]})]
    sc = scenario_from_dict(d)
    ep = simulate(sc, predictor=BigDiskPredictor(), planner=SplinePlanner(ROBOT))
    assert ep.steps[0].plan["status"] == "escape"
    assert "exit plan" in ep.steps[0].plan["message"]
    # the robot drove off (the person stands still near the origin): farther from it than at the start
    assert ep.outcome["end_reason"] != "collision"
    assert math.hypot(*ep.states[-1][:2]) > 0.5 + 0.1
    braking = simulate(sc, predictor=BigDiskPredictor(), planner=SplinePlanner(ROBOT, evasive=False))
    assert braking.steps[0].plan["status"] == "infeasible"


# -- properties ----------------------------------------------------------------------------------------------------

coord = st.integers(-200, 200).map(lambda i: i / 100)


@st.composite
def overlap_situations(draw):
    """A robot at the origin inside one person's walking disk set; up to two other standing people and two box
    obstacles clear of the robot disk."""
    heading, speed = draw(st.floats(-math.pi, math.pi)), draw(st.floats(0.0, ROBOT.v_max))
    radius = draw(st.floats(0.15, 0.6))
    ang = draw(st.floats(-math.pi, math.pi))
    dist = draw(st.floats(0.0, radius + 0.19))
    v = draw(st.tuples(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2)))
    growth = draw(st.floats(0.0, 0.3))
    centres = np.column_stack([dist * math.cos(ang) + v[0] * TIMES, dist * math.sin(ang) + v[1] * TIMES])
    people = [Occupancy.from_disks(TIMES, centres, radius + growth * TIMES)]
    for _ in range(draw(st.integers(0, 2))):
        c = (draw(coord), draw(coord))
        assume(math.hypot(*c) > 0.3 + ROBOT.radius + 0.01)
        people.append(standing_disk(c, 0.3))
    obstacles = []
    for _ in range(draw(st.integers(0, 2))):
        x, y = draw(coord), draw(coord)
        b = box(x, y, x + draw(st.floats(0.1, 1.0)), y + draw(st.floats(0.1, 1.0)))
        assume(b.distance(Point(0, 0)) > ROBOT.radius + 0.01)
        obstacles.append(b)
    return [0.0, 0.0, heading, speed], obstacles, people


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(overlap_situations())
def test_the_exit_never_enters_another_set_or_an_obstacle_and_is_out_no_later_than_braking(situation):
    state, obstacles, people = situation
    problem = make_problem(ROBOT, state, (3, 3), obstacles, people)
    plan = EvasiveFallback(ROBOT).exit_plan(problem, TIMES, "overlap", 0.0)
    brake = braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0)
    assert not plan.collision_free and not plan.ok
    if plan.status == PlanStatus.INFEASIBLE:
        np.testing.assert_allclose(plan.controls, brake.controls)
        return
    assert plan.status == PlanStatus.ESCAPE
    _, pos = dense_centres(plan)
    held = shapely.union_all([set_at(o, 0.0) for o in people[1:]] + obstacles)
    assert min_distance(held, pos) >= ROBOT.radius - 1e-9
    # the criterion, recomputed here at the plan times: unless braking itself drives toward the overlapped
    # person, the exit plan does not, and it is out no later than braking
    if closes_in(brake, people[0]):
        return
    assert not closes_in(plan, people[0])

    def sampled_exit(p):
        gap = np.array([min([float(shapely.distance(set_at(o, t), Point(p.state_at(t)[:2]))) for o in people]
                            + [float(shapely.distance(b, Point(p.state_at(t)[:2]))) for b in obstacles])
                        for t in TIMES]) - ROBOT.radius
        inside = np.flatnonzero(gap < 0)
        if len(inside) == 0:
            return 0.0
        return math.inf if inside[-1] == len(TIMES) - 1 else TIMES[inside[-1] + 1]
    assert sampled_exit(plan) <= sampled_exit(brake) + 1e-9
