"""The evasive fallback (`safeplan.planners.evasive`) and the turning controls it shares with the turn attempt.

Every safety claim is judged by an independent check written here: the plan's states sampled every 10 ms
(at most 6 mm of path at v_max = 0.6 m/s) with `Plan.state_at`, and shapely distances from those centres to
the polygons, never the planners' own clearance figures.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import MultiPoint, Point, box

from reach import Occupancy
from safeplan import DubinsCar, NLPPlanner, PlanStatus, SplinePlanner
from safeplan.plan import Attempt, Planner, braking_plan, make_problem, set_at
from safeplan.planners.evasive import EvasiveFallback
from safeplan.planners.turning import turn_controls

ROBOT = DubinsCar()
HORIZON, DT = 3.0, 0.1
TIMES = DT * np.arange(int(HORIZON / DT) + 1)


def dense_centres(plan, step=0.01):
    """Times (M,) every `step` s over the plan (and at its own times) and the exact robot centres (M, 2) there."""
    ts = np.unique(np.concatenate([np.arange(plan.times[0], plan.times[-1], step), plan.times]))
    return ts, np.array([plan.state_at(t)[:2] for t in ts])


def min_distance(geom, points) -> float:
    """Smallest shapely distance (m) from the points (M, 2) to geom (inf for an empty geometry)."""
    if geom.is_empty:
        return math.inf
    return float(np.min(shapely.distance(geom, shapely.points(points))))


def walking(poly, velocity, t0=0.0, duration=3.0, step=0.25):
    """Occupancy of a polygon translating at `velocity` (m/s) from time t0."""
    times = t0 + np.arange(0.0, duration + 1e-9, step)
    return Occupancy(times, [affinity.translate(poly, velocity[0] * (t - t0), velocity[1] * (t - t0))
                             for t in times])


# -- the turning controls ------------------------------------------------------------------------------------

@pytest.mark.parametrize("turn", [0.3, -1.0, math.pi, -2.5])
def test_turning_on_the_spot_keeps_the_position_and_reaches_the_heading(turn):
    controls = turn_controls(ROBOT, 0.0, turn, DT, 1.0)
    assert len(controls) == math.ceil(abs(turn) / (ROBOT.omega_max * DT) - 1e-9)
    assert np.all(np.abs(controls[:, 1]) <= ROBOT.omega_max + 1e-12)
    end = ROBOT.rollout([1.0, 2.0, 0.5], controls, DT)[-1]
    np.testing.assert_allclose(end, [1.0, 2.0, 0.5 + turn], atol=1e-12)


def test_turning_while_braking_stops_within_the_braking_distance():
    """From 0.6 m/s braking at 1 m/s^2 the car covers v^2 / (2 a) = 0.18 m of arc before it turns on the spot."""
    controls = turn_controls(ROBOT, 0.6, math.pi, DT, 1.0)
    assert np.sum(controls[:, 0] * DT) == pytest.approx(0.18, abs=1e-12)
    assert np.all(controls[6:, 0] == 0.0)
    end = ROBOT.rollout([0.0, 0.0, 0.0], controls, DT)[-1]
    assert end[2] == pytest.approx(math.pi)
    assert math.hypot(end[0], end[1]) <= 0.18


# -- the evasive choice ----------------------------------------------------------------------------------------

def test_a_person_walking_at_the_robot_gets_a_safe_evasive_plan_where_braking_collides():
    """A person 1.5 m ahead walks straight at the standing robot at 0.5 m/s: braking collides, turning aside
    and driving off does not (checked against the person's analytic straight-line motion)."""
    occ = Occupancy.from_disks(TIMES, np.column_stack([1.5 - 0.5 * TIMES, np.zeros_like(TIMES)]), 0.3)
    problem = make_problem(ROBOT, [0, 0, 0, 0.0], (4, 0), humans=[occ])
    brake = braking_plan(ROBOT, problem, TIMES, 1.0, "test", 0.0)
    assert not brake.safe
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    assert plan.status == PlanStatus.EVASIVE and plan.safe and not plan.ok
    assert "evasive plan" in plan.message and "collision-free" in plan.message
    ts, pos = dense_centres(plan)
    gap = np.hypot(pos[:, 0] - (1.5 - 0.5 * ts), pos[:, 1]) - 0.3 - ROBOT.radius
    assert gap.min() >= -1e-3  # the disk polygon is inscribed in the circle: up to 1e-3 m inside it


def test_braking_is_kept_when_nothing_threatens_and_progress_is_not_preferred():
    problem = make_problem(ROBOT, [0, 0, 0, 0.4], (4, 0), obstacles=[box(3, 2, 4, 3)])
    plan = EvasiveFallback(ROBOT, prefer_progress=False).plan(problem, TIMES, "test", 0.0)
    assert plan.status == PlanStatus.BRAKING and plan.safe
    np.testing.assert_allclose(plan.controls, braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0).controls)


def test_hemmed_in_by_standing_sets_every_motion_is_rejected():
    """A ring of static obstacles 0.05 m beyond the robot disk: every motion except braking enters it, and
    braking from rest stands still, so the braking plan (safe) comes back."""
    ring = Point(0, 0).buffer(0.6).difference(Point(0, 0).buffer(0.25))
    problem = make_problem(ROBOT, [0, 0, 0, 0.0], (4, 0), obstacles=[ring])
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    assert plan.status == PlanStatus.BRAKING and plan.safe
    assert plan.diagnostics["evasive"]["choice"] == "wait (brake)"
    np.testing.assert_allclose(plan.states[:, :2], 0.0, atol=1e-12)


class StraightAhead(Planner):
    """A user planner that only drives straight on, with the evasive fallback of the shipped planners."""

    name = "straight"

    def __init__(self):
        self.robot, self.horizon, self.dt = ROBOT, HORIZON, DT
        self.fallback = EvasiveFallback(ROBOT, self.brake_decel)

    def _attempt(self, problem, times, name, context):
        return Attempt(np.tile([0.6, 0.0], (len(times) - 1, 1)), 1, "straight")


def test_the_planner_template_uses_the_fallback_instead_of_braking():
    occ = Occupancy.from_disks(TIMES, np.column_stack([1.5 - 0.5 * TIMES, np.zeros_like(TIMES)]), 0.3)
    plan = StraightAhead().plan([0, 0, 0, 0.0], (4, 0), humans=[occ])
    assert plan.status == PlanStatus.EVASIVE and plan.safe
    assert "solve: the plan failed the exact check" in plan.message


@pytest.mark.parametrize("kind", ["nlp", "spline"])
def test_the_planners_do_not_freeze_where_braking_collides(kind):
    """A wall-like set 0.8 m to the right of a robot heading north closes in at 0.4 m/s, with the goal behind
    it: braking is hit; the planner's plan (a goal-directed one or the evasive one) is safe by the dense check."""
    occ = walking(box(1.0, -3.0, 1.3, 3.0), (-0.4, 0.0), duration=3.0, step=0.1)
    start = [0.0, 0.0, math.pi / 2, 0.0]
    problem = make_problem(ROBOT, start, (4, 0), humans=[occ])
    assert not braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0).safe
    planner = NLPPlanner(ROBOT) if kind == "nlp" else SplinePlanner(ROBOT)
    plan = planner.plan(start, (4, 0), humans=[occ])
    assert plan.safe and plan.status in (PlanStatus.OK, PlanStatus.FALLBACK, PlanStatus.EVASIVE)
    ts, pos = dense_centres(plan)
    wall_x = 1.0 - 0.4 * ts  # the wall's left edge; the sets between samples are unions of neighbours
    assert np.min(wall_x - 0.4 * 0.1 - pos[:, 0]) >= ROBOT.radius - 1e-9
    # without the fallback the same planner brakes into the wall
    plain = (NLPPlanner(ROBOT, evasive=False) if kind == "nlp" else SplinePlanner(ROBOT, evasive=False))
    if not plan.ok:
        assert plain.plan(start, (4, 0), humans=[occ]).status == PlanStatus.INFEASIBLE


# -- properties ---------------------------------------------------------------------------------------------------

coord = st.integers(-250, 250).map(lambda i: i / 100)  # metres, on a 1 cm lattice


offset = st.integers(-60, 60).map(lambda i: i / 100)  # metres


@st.composite
def convex_polygons(draw):
    """The convex hull of 3 to 6 points within 0.6 m of a centre (up to 1.2 m across), with some area."""
    cx, cy = draw(coord), draw(coord)
    pts = [(cx + dx, cy + dy) for dx, dy in draw(st.lists(st.tuples(offset, offset), min_size=3, max_size=6))]
    poly = MultiPoint(pts).convex_hull
    assume(poly.geom_type == "Polygon" and poly.area > 0.02)
    return poly


@st.composite
def situations(draw):
    obstacles = draw(st.lists(convex_polygons(), max_size=2))
    people = []
    for _ in range(draw(st.integers(0, 2))):
        poly = draw(convex_polygons())
        v = draw(st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8)))
        people.append(walking(poly, v, duration=draw(st.sampled_from([1.5, 3.0]))))
    state = [draw(coord), draw(coord), draw(st.floats(-math.pi, math.pi)), draw(st.floats(0.0, ROBOT.v_max))]
    goal = (draw(coord), draw(coord))
    return state, goal, obstacles, people


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(situations())
def test_the_evasive_plan_never_enters_a_set_that_holds_now(situation):
    """An evasive plan never overlaps a static obstacle or a person's set at t0 (otherwise the braking plan comes
    back); when braking is safe the result is safe with at least braking's clearance capped at
    `progress_clearance` (0.2 m, a motion toward the goal) or `enough` (0.5 m, otherwise; compared to the 1 mm
    the choice rounds to)."""
    state, goal, obstacles, people = situation
    problem = make_problem(ROBOT, state, goal, obstacles, people)
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    brake = braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0)
    now = shapely.union_all([set_at(o, 0.0) for o in people] + list(obstacles))
    _, pos = dense_centres(plan)
    if plan.status == PlanStatus.EVASIVE:
        assert min_distance(now, pos) >= ROBOT.radius - 1e-9
    else:
        assert plan.status in (PlanStatus.BRAKING, PlanStatus.INFEASIBLE)
        np.testing.assert_allclose(plan.controls, brake.controls)
    if brake.safe:
        floor = 0.2 if np.hypot(*(plan.states[-1, :2] - goal)) <= np.hypot(*(brake.states[-1, :2] - goal)) - 0.1 \
            else 0.5
        assert plan.safe and plan.clearance >= min(brake.clearance, floor) - 5e-4 - 1e-9


def sets_in_force(occ, t):
    """The prediction's sets that apply at time t (s): both neighbours between output times."""
    if t <= occ.times[0]:
        return [occ.sets[0]]
    if t >= occ.times[-1]:
        return [occ.sets[-1]]
    k = int(np.searchsorted(occ.times, t, side="right")) - 1
    return [occ.sets[k], occ.sets[k + 1]]


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(situations())
def test_the_batched_screen_is_a_lower_bound_on_the_sampled_clearance(situation):
    """The screening clearances of all candidates at once never exceed the clearance of the densely sampled
    trajectory (every 10 ms, shapely distances to the sets in force and to the standing sets)."""
    state, goal, obstacles, people = situation
    problem = make_problem(ROBOT, state, goal, obstacles, people)
    fallback = EvasiveFallback(ROBOT)
    cands = fallback.candidates(problem, TIMES)
    standing = fallback._standing_problem(problem)
    hard, clear = fallback.screen(problem, standing, TIMES, np.stack([u for _, u in cands]))
    for i in range(0, len(cands), 5):
        # a Plan of the candidate, to sample with Plan.state_at
        states = np.column_stack([ROBOT.rollout(state[:3], cands[i][1], DT), np.r_[state[3], cands[i][1][:, 0]]])
        plan = replace(braking_plan(ROBOT, problem, TIMES, 1.0, "", 0.0), controls=cands[i][1], states=states)
        ts, pos = dense_centres(plan)
        pts = shapely.points(pos)
        now = min_distance(standing.obstacle_union, pos) - ROBOT.radius
        gap = min_distance(shapely.union_all(obstacles), pos) - ROBOT.radius if obstacles else math.inf
        for occ in people:
            for t, p in zip(ts, pts):
                for g in sets_in_force(occ, t):
                    gap = min(gap, float(shapely.distance(g, p)) - ROBOT.radius)
        assert hard[i] <= now + 1e-9, cands[i][0]
        assert clear[i] <= gap + 1e-9, cands[i][0]


def first_contact(plan, occ, step=0.01):
    """(time, speed): the first 10 ms sample at which the disk meets a set in force, and the plan's speed there."""
    ts, pos = dense_centres(plan, step)
    for t, p in zip(ts, shapely.points(pos)):
        if any(float(shapely.distance(g, p)) < ROBOT.radius for g in sets_in_force(occ, t)):
            return t, float(plan.control_at(t)[0])
    return math.inf, 0.0


def test_an_imminent_unavoidable_contact_finds_the_robot_at_rest():
    """A set growing 0.5 m/s sweeps over a robot at rest at 1.5 m/s: every motion meets it within 0.5 s. Ranked
    by the latest contact alone (imminent = 0) the robot drives off and is met while moving; with passive
    safety it waits and is at rest when the set arrives (10 ms samples against the sets in force)."""
    occ = Occupancy.from_disks(TIMES, np.column_stack([1.2 - 1.5 * TIMES, np.full_like(TIMES, -0.1)]),
                               0.3 + 0.5 * TIMES)
    problem = make_problem(ROBOT, [0, 0, math.pi / 2, 0.0], (4, 0), humans=[occ])
    latest = EvasiveFallback(ROBOT, imminent=0.0).plan(problem, TIMES, "test", 0.0)
    t_latest, v_latest = first_contact(latest, occ)
    assert t_latest <= 0.5 + 0.1 and v_latest > 0.05
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    t_hit, v_hit = first_contact(plan, occ)
    assert t_hit < math.inf and v_hit <= 0.05 and not plan.safe


@pytest.mark.parametrize("x0, y0, grow, heading", [(-0.6, 1.2, 0.8, 0.85 * math.pi), (-0.6, 1.5, 0.6, math.pi),
                                                   (-0.5, 2.0, 0.7, 2.6)])
def test_when_every_motion_meets_the_set_the_robot_keeps_out_of_the_persons_lane(x0, y0, grow, heading):
    """A person walks at 1.3 m/s along the line x = x0 toward the robot's side, predicted by a disk around their
    true position growing 0.4 + grow t m: every motion of the robot (at 0.5 m/s, heading toward the line) meets
    the set. Ranked by the latest contact alone (likely_enough = 0) the plan's centre comes closer to the true
    person; ranked first by the distance to the set's centroid (the true position here) it stays at least 0.4 m
    (the two radii) from them: judged every 10 ms against the analytic track."""
    robot = DubinsCar(v_max=1.0)

    def track(t):
        return np.column_stack([np.full_like(t, x0), y0 - 1.3 * t])
    occ = Occupancy.from_disks(TIMES, track(TIMES), 0.4 + grow * TIMES)
    problem = make_problem(robot, [0, 0, heading, 0.5], (-4, 0), humans=[occ])
    gaps = []
    for fallback in (EvasiveFallback(robot), EvasiveFallback(robot, likely_enough=0.0)):
        plan = fallback.plan(problem, TIMES, "test", 0.0)
        assert not plan.safe                                     # every motion meets the predicted set
        ts, pos = dense_centres(plan)
        gaps.append(float(np.min(np.hypot(*(pos - track(ts)).T))))
    likely, latest = gaps
    assert likely >= 0.4 and likely > latest + 0.05
