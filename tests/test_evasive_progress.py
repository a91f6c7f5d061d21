"""The evasive choice's preference for progress (`EvasiveFallback`, `prefer_progress`): among the candidates
that keep `enough` clearance, the one ending nearest the goal; the safest one when none keeps enough.

Clearances are judged independently: the motions' centres sampled every 10 ms (`Plan.state_at`, or the exact
rollout of each candidate's controls), against the people's analytic disk motion."""
import math

import numpy as np
import pytest
from shapely.geometry import Point

from reach import Occupancy
from safeplan import DubinsCar, PlanStatus
from safeplan.plan import make_problem
from safeplan.planners.evasive import EvasiveFallback

ROBOT = DubinsCar()
HORIZON, DT = 3.0, 0.1
TIMES = DT * np.arange(int(HORIZON / DT) + 1)
FINE = np.arange(0.0, HORIZON + 1e-9, 0.01)


def fine_centres(controls, state):
    """Robot centres (M, 2) at the times FINE (s) of the controls (N, 2) held over the plan steps."""
    k = np.minimum((FINE / DT).astype(int), len(controls) - 1)
    dense = np.repeat(controls, 10, axis=0)[: len(FINE) - 1]
    states = ROBOT.rollout(state[:3], dense, 0.01)
    assert len(states) == len(FINE) and np.all(k >= 0)
    return states[:, :2]


def disk_clearance(centres, person_xy, person_r):
    """Smallest distance (m) between the robot disk at the centres (M, 2) and the person's disk at FINE."""
    return float(np.min(np.hypot(*(centres - person_xy).T) - person_r - ROBOT.radius))


def test_a_progress_making_candidate_with_enough_clearance_is_chosen():
    """A person stands 3 m to the side: nothing threatens, and no motion from rest can end nearer the goal
    (4 m ahead) than 4 - v_max * 3 s = 2.2 m, which driving straight on does; braking ends 4 m away."""
    occ = Occupancy.from_disks(TIMES, np.tile([0.0, 3.0], (len(TIMES), 1)), 0.3)
    state = [0.0, 0.0, 0.0, 0.0]
    problem = make_problem(ROBOT, state, (4.0, 0.0), humans=[occ])
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    assert plan.status == PlanStatus.EVASIVE and plan.collision_free
    end = plan.states[-1, :2]
    assert math.hypot(end[0] - 4.0, end[1]) == pytest.approx(4.0 - ROBOT.v_max * HORIZON, abs=1e-6)
    centres = np.array([plan.state_at(t)[:2] for t in FINE])
    assert disk_clearance(centres, np.array([0.0, 3.0]), 0.3) >= 0.5 - 1e-3


def test_no_progress_is_taken_when_every_motion_ends_farther_from_the_goal():
    """The goal is where the robot stands: every motion ends farther from it than braking, so braking stays."""
    occ = Occupancy.from_disks(TIMES, np.tile([0.0, 3.0], (len(TIMES), 1)), 0.3)
    problem = make_problem(ROBOT, [0.0, 0.0, 0.0, 0.0], (0.0, 0.0), humans=[occ])
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    assert plan.status == PlanStatus.BRAKING
    np.testing.assert_allclose(plan.states[:, :2], 0.0, atol=1e-12)


def test_progress_with_less_clearance_beats_the_most_clearance_away_from_the_goal():
    """Two people stand 1.5 m ahead, 0.75 m to either side: driving straight on passes between them with
    0.75 - 0.3 - 0.2 = 0.25 m clearance (>= progress_clearance, 0.2 m) and ends 4 - 0.6 * 3 = 2.2 m from the
    goal, the nearest any motion can end; braking keeps 1.18 m but gains nothing. Straight on is chosen; with
    prefer_progress off, braking (its clearance is beyond `enough`)."""
    centres = [(1.5, 0.75), (1.5, -0.75)]
    people = [Occupancy.from_disks(TIMES, np.tile(c, (len(TIMES), 1)), 0.3) for c in centres]
    state = [0.0, 0.0, 0.0, 0.0]
    problem = make_problem(ROBOT, state, (4.0, 0.0), humans=people)
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    assert plan.status == PlanStatus.EVASIVE and plan.collision_free
    assert math.hypot(*(plan.states[-1, :2] - [4.0, 0.0])) == pytest.approx(2.2, abs=1e-6)
    got = np.array([plan.state_at(t)[:2] for t in FINE])
    assert min(disk_clearance(got, np.array(c), 0.3) for c in centres) >= 0.2 - 1e-3
    assert EvasiveFallback(ROBOT, prefer_progress=False).plan(problem, TIMES, "test", 0.0).status == \
        PlanStatus.BRAKING


@pytest.mark.parametrize("speed, start", [(0.5, 2.0), (0.6, 2.4), (0.4, 1.5), (0.8, 2.2)])
def test_without_a_safe_progress_the_safest_candidate_is_chosen(speed, start):
    """A person walks along the x-axis straight at the standing robot, from the goal's side. Every candidate's
    clearance, end and clearance to the person's disk at t0 (held: hard rejection) are measured independently.
    When some candidate keeps 0.2 m, ends 0.1 m nearer the goal than braking and stays out of the disk at t0, the
    choice does the same (to 2 mm); otherwise it keeps the largest clearance any candidate keeps (to 2 mm),
    capped at `enough`."""
    xy = np.column_stack([start - speed * TIMES, np.zeros_like(TIMES)])
    occ = Occupancy.from_disks(TIMES, xy, 0.3)
    state = [0.0, 0.0, 0.0, 0.0]
    goal = np.array([4.0, 0.0])
    problem = make_problem(ROBOT, state, goal, humans=[occ])
    fallback = EvasiveFallback(ROBOT)
    person = np.column_stack([start - speed * FINE, np.zeros_like(FINE)])
    measured = []
    for _, u in fallback.candidates(problem, TIMES):
        c = fine_centres(ROBOT.clip_controls(u), state)
        now = disk_clearance(c, np.tile([start, 0.0], (len(FINE), 1)), 0.3)   # the set that holds at t0
        measured.append((disk_clearance(c, person, 0.3), math.hypot(*(c[-1] - goal)), now))
    brake_end = measured[0][1]
    # the exact check holds both neighbouring sets of an output interval over it: up to speed * DT more
    # conservative than the person's true disk, so "surely progress" asks that much more clearance
    slack = speed * DT
    surely = [m for m in measured[1:] if m[0] >= 0.2 + slack and m[1] <= brake_end - 0.1 - 1e-6 and m[2] >= slack]
    plan = fallback.plan(problem, TIMES, "test", 0.0)
    got = disk_clearance(np.array([plan.state_at(t)[:2] for t in FINE]), person, 0.3)
    end = math.hypot(*(plan.states[-1, :2] - goal))
    progressed = got >= 0.2 - 2e-3 and end <= brake_end - 0.1 + 1e-6
    best = max(m[0] for m in measured)
    assert progressed or got >= min(best, fallback.enough) - slack - 2e-3
    if surely:
        assert progressed and end <= min(m[1] for m in surely) + 0.05 + 1e-6      # nearest the goal, to 10 cm


def test_progress_is_never_taken_into_a_set_that_holds_now():
    """A standing person sits between the robot and the goal: the straight motion enters the set at t0 and is
    rejected; the chosen motion keeps its disk out of that set (dense check) and gains on the goal around it."""
    occ = Occupancy.from_disks(TIMES, np.tile([1.2, 0.0], (len(TIMES), 1)), 0.3)
    state = [0.0, 0.0, 0.0, 0.0]
    problem = make_problem(ROBOT, state, (4.0, 0.0), humans=[occ])
    plan = EvasiveFallback(ROBOT).plan(problem, TIMES, "test", 0.0)
    centres = np.array([plan.state_at(t)[:2] for t in FINE])
    now = Point(1.2, 0.0).buffer(0.3)
    assert float(min(now.distance(Point(*c)) for c in centres)) >= ROBOT.radius - 1e-3
    if plan.status == PlanStatus.EVASIVE:
        assert math.hypot(*(plan.states[-1, :2] - [4.0, 0.0])) <= 4.0 - 0.1
