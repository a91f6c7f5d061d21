"""Predictions shorter than the plan (`safeplan.planners.extension`) and the swerve candidates of the evasive
fallback, judged against constructed walkers whose true motion is known in closed form.

The walkers move at constant velocity; their predictions are disks around the true centre growing linearly
in time (what a constant-velocity predictor with growing margins produces). Safety is judged on the robot's
exact centres (`Plan.state_at`) every 10 ms against the walker's true centre, never on the planners' own
clearance figures.
"""
import math
import time

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint

from reach import Occupancy
from safeplan import DubinsCar, NLPPlanner, PlanStatus, SplinePlanner
from safeplan.errors import PlannerError
from safeplan.plan import braking_plan, make_problem, set_at
from safeplan.planners.evasive import EvasiveFallback, swerve_controls
from safeplan.planners.extension import extend_all, extend_occupancy, last_motion, swept
from safeplan.robot import rollout_unchecked

ROBOT = DubinsCar(v_max=1.0, omega_max=1.1, radius=0.25)
WALKER_RADIUS = 0.2           # m: the person's body (the planners get the sets grown by it)
PRED_TIMES = 0.4 * np.arange(5)   # s: a 1.6 s prediction every 0.4 s, as the recorded-data predictors give


def walker(start, velocity, t):
    """True centre(s) (m) of a constant-velocity walker at time(s) t (s)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    return np.asarray(start, float)[None] + np.asarray(velocity, float)[None] * t[:, None]


def prediction(start, velocity, r0=0.15, rate=0.2, times=PRED_TIMES):
    """Disks around the walker's true centre, radius r0 + rate t, grown by the body radius (m)."""
    return Occupancy.from_disks(times, walker(start, velocity, times), r0 + rate * times + WALKER_RADIUS)


def true_gap(plan, start, velocity, step=0.01) -> float:
    """Smallest distance (m) between the robot disk along the plan and the walker's true body."""
    ts = np.unique(np.concatenate([np.arange(plan.times[0], plan.times[-1], step), plan.times]))
    robot = np.array([plan.state_at(t)[:2] for t in ts])
    return float(np.min(np.hypot(*(robot - walker(start, velocity, ts)).T))) - ROBOT.radius - WALKER_RADIUS


# -- the extension itself ----------------------------------------------------------------------------------

def test_extension_contains_the_analytic_continuation_of_moving_growing_disks():
    """Disks moving at (1.2, -0.5) m/s and growing 0.2 m/s: the extension to 3 s contains the disk the same
    motion gives at each new time and the held last set, and is the swept capsule between them."""
    start, vel = (1.0, 2.0), (1.2, -0.5)
    occ = prediction(start, vel, r0=0.3, rate=0.2)
    ext = extend_occupancy(occ, 3.0)
    assert np.allclose(ext.times, [0, 0.4, 0.8, 1.2, 1.6, 2.0, 2.4, 2.8, 3.0])   # ends at 3 s exactly
    for t, g in zip(ext.times[5:], ext.sets[5:]):
        c = walker(start, vel, t)[0]
        truth = shapely.Point(c).buffer(0.3 + 0.2 * t + WALKER_RADIUS - 1e-3, quad_segs=64)
        assert g.contains(truth), t
        assert g.contains(occ.sets[-1])
        # and it is the exact sweep (the capsule from the 1.6 s centre to the centre at t, of the radius at t)
        # to within the copies' pad (0.05 m) and the polygons' circumscription
        c16 = walker(start, vel, 1.6)[0]
        capsule = shapely.LineString([c16, c]).buffer(0.3 + 0.2 * t + WALKER_RADIUS, quad_segs=64)
        assert g.hausdorff_distance(capsule) < 0.05 + 0.01


def test_the_held_set_misses_a_walker_that_the_extension_covers():
    """The reason for the extension: at 3 s a 1.5 m/s walker is 2.1 m past the 1.6 s centre, 1.4 m outside its set."""
    start, vel = (0.0, 0.0), (1.5, 0.0)
    occ = prediction(start, vel)
    ext = extend_occupancy(occ, 3.0)
    p3 = shapely.Point(walker(start, vel, 3.0)[0])
    assert set_at(occ, 3.0).distance(p3) > 1.4           # the held set is far from the person at 3 s
    assert set_at(ext, 3.0).contains(p3)


def test_extension_leaves_long_enough_single_and_empty_occupancies_alone():
    occ = prediction((0, 0), (1, 0))
    assert extend_occupancy(occ, 1.6) is occ
    assert extend_occupancy(occ, 1.0) is occ
    single = Occupancy([0.0], [shapely.Point(0, 0).buffer(0.5)])
    assert extend_occupancy(single, 3.0) is single and last_motion(single) is None
    empty_last = Occupancy([0.0, 0.5], [shapely.Point(0, 0).buffer(0.5), shapely.Polygon()])
    assert extend_occupancy(empty_last, 3.0) is empty_last


def test_extension_keeps_truncation_and_passes_other_objects_on():
    occ = Occupancy(PRED_TIMES, [shapely.Point(t, 0).buffer(0.3) for t in PRED_TIMES], truncated_from=1.2)
    ext = extend_occupancy(occ, 3.0)
    assert ext.truncated_from == 1.2 and ext.is_truncated_by(3.0)
    out = extend_all([occ, "not an occupancy"], 3.0)
    assert out[1] == "not an occupancy" and out[0].t_end >= 3.0
    assert extend_all(occ, 3.0)[0].t_end >= 3.0


@settings(max_examples=40, deadline=None)
@given(pts=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), min_size=3, max_size=8),
       shift=st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8)), grow=st.floats(0.0, 0.3),
       t_final=st.floats(0.5, 4.0))
def test_extension_is_never_smaller_than_holding(pts, shift, grow, t_final):
    """For any polygon moving by `shift` and growing by `grow` per step, every extended set contains the last
    set (never smaller than holding) and the last set moved on by j steps and grown by j steps' growth."""
    base = MultiPoint(pts).convex_hull.buffer(0.05)
    sets = [shapely.affinity.translate(base.buffer(grow * k), *(np.asarray(shift) * k)) for k in range(3)]
    occ = Occupancy([0.0, 0.5, 1.0], sets)
    ext = extend_occupancy(occ, t_final)
    assert abs(ext.t_end - max(t_final, 1.0)) < 1e-9
    assert np.all(np.diff(ext.times) > 0)
    d, g, dt = last_motion(occ)
    for t, e in zip(ext.times[3:], ext.sets[3:]):
        j = (t - 1.0) / dt                      # output steps after the end (the last one may be partial)
        assert e.buffer(1e-7).contains(sets[-1])
        moved = shapely.affinity.translate(sets[-1], *(j * d))
        assert e.buffer(1e-7).contains(moved)
        # and grown by j g (0.97: the polygons' chords lie within 2 % of the radius inside the true offset)
        assert e.buffer(1e-7).contains(moved.buffer(0.97 * j * g))


def test_swept_contains_every_intermediate_copy():
    sq = shapely.box(0, 0, 0.2, 0.2)
    s = swept(sq, (1.0, 0.3), 0.0, spacing=0.1)
    for f in np.linspace(0, 1, 37):
        assert s.buffer(1e-9).contains(shapely.affinity.translate(sq, 1.0 * f, 0.3 * f))


def test_beyond_prediction_and_extend_by_are_checked():
    with pytest.raises(PlannerError, match="beyond_prediction"):
        SplinePlanner(ROBOT, beyond_prediction="grow")
    with pytest.raises(PlannerError, match="beyond_prediction"):
        NLPPlanner(ROBOT, beyond_prediction=None)
    for bad in (0.0, -1.0, math.nan, "soon"):
        with pytest.raises(PlannerError, match="extend_by"):
            SplinePlanner(ROBOT, extend_by=bad)


def test_extend_by_stops_the_extension_and_ends_on_time():
    """extend_by = 0.5 s on a 1.6 s prediction with 0.4 s steps: sets at 2.0 s (one whole step) and 2.1 s (a
    quarter step further: moved and grown by 1.25 steps), then the planner holds the 2.1 s set."""
    start, vel = (1.0, 2.0), (1.2, -0.5)
    occ = prediction(start, vel, r0=0.3, rate=0.2)
    ext = extend_all([occ], 3.0, 0.5)[0]
    assert np.allclose(ext.times, [0, 0.4, 0.8, 1.2, 1.6, 2.0, 2.1])
    c = walker(start, vel, 2.1)[0]
    assert ext.sets[-1].contains(shapely.Point(c).buffer(0.3 + 0.2 * 2.1 + WALKER_RADIUS - 1e-3, quad_segs=64))
    assert not ext.sets[-1].buffer(-0.06).contains(shapely.Point(walker(start, vel, 2.2)[0]).buffer(
        0.3 + 0.2 * 2.2 + WALKER_RADIUS))          # not carried on further than asked


# -- a crossing walker beyond the prediction's end -----------------------------------------------------------

# The robot starts along +x at 1 m/s; a walker crosses its path at 1.5 m/s where the robot is about 2.6-2.9 s
# later (where depends on each planner's speed along its plan): inside the plan's
# 3 s horizon but after the 1.6 s prediction ends.
CROSS_VEL = (0.0, 1.5)
CROSS_STATE, CROSS_GOAL = np.array([0.0, 0.0, 0.0, 1.0]), np.array([8.0, 0.0])


@pytest.mark.parametrize("kind, start", [("spline", (2.7, -4.2)), ("nlp", (3.0, -4.4))])
def test_a_held_prediction_lets_the_plan_drive_into_the_walkers_3s_position(kind, start):
    """Holding the 1.6 s set, the verified plan meets the true walker before its end; extending the
    prediction to the plan's end (extend_by = inf), the plan is verified against the extended sets and keeps
    clear of the true walker over the whole horizon."""
    cls = SplinePlanner if kind == "spline" else NLPPlanner
    occ = prediction(start, CROSS_VEL)
    held = cls(ROBOT, beyond_prediction="hold").plan(CROSS_STATE, CROSS_GOAL, humans=[occ])
    assert held.ok
    assert true_gap(held, start, CROSS_VEL) < 0.0        # the plan runs into the walker after 1.6 s
    extended = cls(ROBOT, extend_by=math.inf).plan(CROSS_STATE, CROSS_GOAL, humans=[occ])
    assert extended.collision_free        # verified against the extended sets (a planner or evasive plan)
    assert true_gap(extended, start, CROSS_VEL) > 0.0


# -- a head-on walker and the swerve ---------------------------------------------------------------------------

# The robot stands at the origin facing +x; a walker comes straight at it from 3.4 m at 1.5 m/s and reaches
# it in about 2 s. Turning 90 deg on the spot takes 1.4 s (the robot stays in the lane); swerving (turning while
# driving) leaves the lane at once.
HEAD_START, HEAD_VEL = (3.4, 0.0), (-1.5, 0.0)


def head_on_problem():
    occ = prediction(HEAD_START, HEAD_VEL, r0=0.15, rate=0.35)
    return make_problem(ROBOT, [0.0, 0.0, 0.0, 0.0], [6.0, 0.0], humans=[extend_occupancy(occ, 3.0)])


def test_swerve_controls_turn_while_driving_then_go_straight():
    u = swerve_controls(ROBOT, 0.8, math.pi / 2, 0.1, 30)
    assert u.shape == (30, 2) and np.all(u[:, 0] == 0.8)
    k = math.ceil((math.pi / 2) / (1.1 * 0.1))
    assert np.all(np.abs(u[:k, 1]) <= 1.1 + 1e-12) and np.all(u[k:, 1] == 0)
    pose = rollout_unchecked(np.zeros(3), u, np.full(30, 0.1))
    assert abs(pose[k, 2] - math.pi / 2) < 1e-9                  # the heading turned by exactly 90 deg
    radius = 0.8 * k * 0.1 / (math.pi / 2)                        # the arc's radius
    assert np.allclose(pose[k, :2], [radius, radius], atol=1e-9)


def test_head_on_walker_the_evasive_plan_steps_out_of_the_lane():
    """No plan keeps clear of the growing sets (the robot stands in the walker's lane); braking (standing) is hit
    by the true walker, and the evasive plan is not."""
    problem = head_on_problem()
    times = np.arange(31) * 0.1
    fallback = EvasiveFallback(ROBOT)
    names = [name for name, _ in fallback.candidates(problem, times)]
    assert sum(n.startswith("swerve") for n in names) == 2 * (7 + len(fallback._away_turns(problem)))
    plan = fallback.plan(problem, times, "test", time.perf_counter())
    braking = braking_plan(ROBOT, problem, times, 1.0, "test", time.perf_counter())
    assert true_gap(braking, HEAD_START, HEAD_VEL) < 0.0
    assert plan.status == PlanStatus.EVASIVE
    assert true_gap(plan, HEAD_START, HEAD_VEL) > 0.0


def test_head_on_walker_the_planners_avoid_the_true_walker():
    """The whole planner (attempts, then the evasive plan) keeps the robot clear of the true head-on walker over
    the horizon, and its first 0.5 s (what the closed loop executes before replanning) too."""
    occ = prediction(HEAD_START, HEAD_VEL, r0=0.15, rate=0.35)
    for cls in (SplinePlanner, NLPPlanner):
        plan = cls(ROBOT).plan([0.0, 0.0, 0.0, 0.0], [6.0, 0.0], humans=[occ])
        assert true_gap(plan, HEAD_START, HEAD_VEL) > 0.0, (cls.__name__, plan.status, plan.message)


@pytest.mark.parametrize("x0, y0, grow, heading", [(-0.6, 1.5, 0.6, math.pi), (-0.5, 2.0, 0.7, 2.6)])
def test_swerving_keeps_farther_from_a_walker_crossing_toward_the_robot(x0, y0, grow, heading):
    """A person walks at 1.3 m/s along x = x0 toward the robot's side (the lane situations of
    tests/test_evasive.py), predicted by a disk around the true position growing 0.4 + grow t m, so every motion
    meets the set. With the swerve candidates the evasive plan's centre stays at least 0.05 m farther from the
    true person (every 10 ms against the analytic track) than with the turn-on-the-spot ones alone, and more
    than the two radii (0.4 m) away."""
    robot = DubinsCar(v_max=1.0)
    times = np.arange(31) * 0.1

    def track(t):
        return np.column_stack([np.full_like(t, x0), y0 - 1.3 * t])
    occ = Occupancy.from_disks(times, track(times), 0.4 + grow * times)
    problem = make_problem(robot, [0, 0, heading, 0.5], (-4, 0), humans=[occ])
    gaps = {}
    for swerve in (False, True):
        plan = EvasiveFallback(robot, swerve=swerve).plan(problem, times, "test", 0.0)
        assert not plan.safe
        ts = np.unique(np.concatenate([np.arange(0, 3, 0.01), plan.times]))
        pos = np.array([plan.state_at(t)[:2] for t in ts])
        gaps[swerve] = float(np.min(np.hypot(*(pos - track(ts)).T)))
    assert gaps[True] >= 0.4 and gaps[True] > gaps[False] + 0.05
