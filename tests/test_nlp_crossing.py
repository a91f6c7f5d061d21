"""The NLP planner with a person crossing its path (random crossing point, speed, size, timing and start speed),
in the receding horizon: every plan is either verified (status ok or fallback, its executed trajectory clear of
the person) or an honest non-ok status with a message; never an ok plan with a collision.

The person is an analytic disk (`Occupancy.from_disks`, whose polygons contain the disks), and safety is judged
independently of the planner: the executed trajectory every 5 ms (`Plan.state_at`) against the disk's exact
centre at that time, the robot disk and the person disk touching when their centres are closer than the sum of
the radii.
"""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from reach import Occupancy
from safeplan import DubinsCar, NLPPlanner, PlanStatus

ROBOT = DubinsCar()
PERIOD = 0.5
_PLANNER = {}
VERIFIED = {PlanStatus.OK, PlanStatus.FALLBACK}


def nlp():
    if "nlp" not in _PLANNER:
        _PLANNER["nlp"] = NLPPlanner(ROBOT)
    _PLANNER["nlp"].reset()
    return _PLANNER["nlp"]


# derandomize: the same 12 examples on every run, so that the "mostly verified" count below (a quality bound on
# the planner, not a safety property) cannot fail one CI run in many on a rare hard crossing (e.g. a 0.39 m person
# crossing 1 m ahead of a robot moving at 0.375 m/s: 4 of 10 replans `evasive`); the safety assertions hold on
# every example hypothesis draws
@settings(max_examples=12, deadline=None, derandomize=True)
@given(cross_x=st.floats(0.8, 2.2), speed=st.floats(0.3, 1.0), radius=st.floats(0.15, 0.4),
       arrive=st.floats(1.0, 4.0), v0=st.floats(0.0, 0.6), side=st.sampled_from([-1.0, 1.0]))
def test_crossing_person_gets_a_verified_plan_or_an_honest_status(cross_x, speed, radius, arrive, v0, side):
    # the person reaches the robot's straight line y = 0 at x = cross_x at time `arrive`, walking along +-y
    start = np.array([cross_x, -side * speed * arrive])
    vel = np.array([0.0, side * speed])

    def center(t):
        return start + np.outer(np.atleast_1d(t), vel)

    goal = np.array([3.0, 0.0])
    planner = nlp()
    state, t = np.array([0.0, 0.0, 0.0, v0]), 0.0
    statuses = []
    for _ in range(10):
        times = t + np.arange(0.0, 4.0 + 1e-9, 0.1)
        occ = Occupancy.from_disks(times, center(times), radius)
        plan = planner.plan(state, goal, humans=[occ], t0=t)
        statuses.append(plan.status)
        assert plan.message, plan.status
        if plan.status in VERIFIED:
            assert plan.collision_free and plan.clearance >= 0.0, plan.message
            ts = np.arange(plan.times[0], plan.times[-1] + 1e-12, 0.005)
            pos = np.array([plan.state_at(s)[:2] for s in ts])
            gap = np.min(np.hypot(*(pos - center(ts)).T)) - radius - ROBOT.radius
            assert gap >= -1e-9, (plan.status, plan.message, gap)
        else:  # honest: not ok, and says why
            assert not plan.ok and len(plan.message) > 20, (plan.status, plan.message)
        t += PERIOD
        state = np.r_[plan.state_at(t), plan.control_at(t - 1e-9)[0]]
        if math.hypot(*(state[:2] - goal)) < 0.3:
            break
    # mostly verified plans: at most a few replans where every attempt fails (e.g. cross_x 2.09, speed 0.81 m/s,
    # radius 0.25 m, arrive 3.5 s, from rest: two of ten replans end at IPOPT's iteration limit or with a plan 2 cm
    # short of the exact check; those are honest `evasive` plans)
    assert sum(s in VERIFIED for s in statuses) >= len(statuses) - 3, statuses
