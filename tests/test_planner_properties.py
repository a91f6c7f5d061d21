"""Property-based tests of both planners: random polygons, people, start states and goals.

Whatever the input, a planner either raises an error of ours (a `SafeplanError`, e.g. for a degenerate
polygon) or returns a Plan; a plan that claims to be collision-free (every ok plan, and safe braking or evasive
plans) passes an independent dense check written here: the plan's states every 10 ms (at most 6 mm of path at
v_max = 0.6 m/s, `Plan.state_at`) against the polygons at their times with shapely directly (between two
output times of a prediction both neighbouring sets apply, before its first time the first set and after its
last time the last set); an evasive plan never enters a set that holds at the start.
"""
import math

import numpy as np
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import MultiPoint, Polygon

from reach import Occupancy
from safeplan import DubinsCar, NLPPlanner, PlanStatus, SplinePlanner
from safeplan.errors import SafeplanError

ROBOT = DubinsCar()
_PLANNERS = {}


def planner(kind):
    """One planner of each kind for the whole module (construction builds the NLP once)."""
    if kind not in _PLANNERS:
        _PLANNERS[kind] = NLPPlanner(ROBOT) if kind == "nlp" else SplinePlanner(ROBOT)
    p = _PLANNERS[kind]
    p.reset()
    return p


def dense_samples(plan, step=0.01):
    """Times (M,) every `step` s over the plan (and its own times) and the exact centres (M, 2) there."""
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


def dense_gap(plan, obstacles, people) -> float:
    """Smallest distance (m) from the sampled robot centres to any polygon in force, minus the robot radius."""
    ts, pos = dense_samples(plan)
    pts = shapely.points(pos)
    gap = math.inf
    if obstacles:
        gap = min(gap, float(np.min(shapely.distance(shapely.union_all(obstacles), pts))))
    for occ in people:
        for t, p in zip(ts, pts):
            for g in sets_in_force(occ, t):
                if not g.is_empty:
                    gap = min(gap, float(shapely.distance(g, p)))
    return gap - ROBOT.radius


coord = st.integers(-300, 300).map(lambda i: i / 100)  # metres, on a 1 cm lattice


offset = st.integers(-60, 60).map(lambda i: i / 100)  # metres


def small_hull(draw):
    """The convex hull of 3 to 6 points within 0.6 m of a centre: a polygon up to 1.2 m across (or degenerate)."""
    cx, cy = draw(coord), draw(coord)
    return MultiPoint([(cx + dx, cy + dy) for dx, dy in draw(st.lists(st.tuples(offset, offset), min_size=3,
                                                                      max_size=6))]).convex_hull


@st.composite
def polygons(draw):
    """Mostly convex polygons, sometimes a raw ring (possibly self-intersecting or degenerate: our error)."""
    if draw(st.integers(0, 7)) == 0:
        return Polygon(draw(st.lists(st.tuples(coord, coord), min_size=3, max_size=5)))
    return small_hull(draw)


@st.composite
def people(draw):
    poly = small_hull(draw)
    assume(poly.geom_type == "Polygon" and poly.area > 0.02)
    v = draw(st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8)))
    duration = draw(st.sampled_from([1.5, 3.0]))
    times = np.arange(0.0, duration + 1e-9, 0.25)
    return Occupancy(times, [affinity.translate(poly, v[0] * t, v[1] * t) for t in times])


@st.composite
def queries(draw):
    obstacles = draw(st.lists(polygons(), max_size=3))
    humans = draw(st.lists(people(), max_size=2))
    state = [draw(coord), draw(coord), draw(st.floats(-math.pi, math.pi)), draw(st.floats(0.0, ROBOT.v_max))]
    goal = (draw(st.floats(-6.0, 6.0)), draw(st.floats(-6.0, 6.0)))
    return state, goal, obstacles, humans


def check_query(kind, query):
    state, goal, obstacles, humans = query
    try:
        plan = planner(kind).plan(state, goal, obstacles, humans)
    except SafeplanError as exc:  # an error of ours, naming the bad value
        assert "obstacle" in str(exc)
        return
    assert isinstance(plan.status, PlanStatus)
    assert plan.controls.shape == (30, 2) and np.all(np.isfinite(plan.states))
    assert np.all(plan.controls[:, 0] >= 0) and np.all(plan.controls[:, 0] <= ROBOT.v_max + 1e-12)
    assert np.all(np.abs(plan.controls[:, 1]) <= ROBOT.omega_max + 1e-12)
    if plan.ok:
        assert plan.collision_free
    if plan.collision_free:
        assert dense_gap(plan, obstacles, humans) >= -1e-9, plan.message
    if plan.status == PlanStatus.EVASIVE:  # never into a set that holds now (nor a static obstacle)
        now = [occ.sets[0] for occ in humans]
        assert dense_gap(plan, list(obstacles) + now, []) >= -1e-9, plan.message


SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])


@SETTINGS
@given(queries())
def test_nlp_plans_are_what_they_claim(query):
    check_query("nlp", query)


@SETTINGS
@given(queries())
def test_spline_plans_are_what_they_claim(query):
    check_query("spline", query)
