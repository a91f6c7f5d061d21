"""The NLP planner's stalled warm start (`safeplan.planners.nlp_progress`): a verified warm plan that gains
little toward the target is compared with a cold solve, and the cold plan is taken only when it is verified and
gains more. Judged on constructed attempts whose gains are known by construction (straight lines at known
speeds), and on the planner itself after the set that made it detour has gone."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from shapely.geometry import box

from reach import Occupancy
from safeplan import DubinsCar, NLPPlanner
from safeplan.errors import PlannerError
from safeplan.plan import Attempt, make_problem
from safeplan.planners.nlp_progress import (
    MIN_EXTRA_GAIN,
    required_gain,
    restart_if_stalled,
    target_gain,
)

ROBOT = DubinsCar(v_max=1.0)
HORIZON, DT = 3.0, 0.1
TIMES = DT * np.arange(int(HORIZON / DT) + 1)
PLANNER = SimpleNamespace(robot=ROBOT, horizon=HORIZON, stall_fraction=0.25)
GOAL = np.array([6.0, 0.0])


def straight(heading: float, speed: float, start=(0.0, 0.0)) -> Attempt:
    """An attempt whose spline positions drive straight along `heading` (rad) at `speed` (m/s) from `start`; its
    controls (speed, no turn) are those positions' for heading 0 (the problems' start heading)."""
    u = np.tile([speed, 0.0], (len(TIMES) - 1, 1))
    pos = np.asarray(start) + np.outer(speed * TIMES, [math.cos(heading), math.sin(heading)])
    return Attempt(u, 7, f"straight {heading:.2f}", {"spline_positions": pos})


def problem_with(humans=(), obstacles=()):
    return make_problem(ROBOT, [0.0, 0.0, 0.0, 0.5], GOAL, obstacles, humans)


def test_the_gain_is_the_distance_won_toward_the_target():
    problem = problem_with()
    assert target_gain(problem, GOAL, straight(0.0, 1.0)) == pytest.approx(3.0)           # 6 m -> 3 m
    side = target_gain(problem, GOAL, straight(math.pi / 2, 1.0))                           # 6 m -> hypot(6, 3)
    assert side == pytest.approx(6.0 - math.hypot(6.0, 3.0))
    assert target_gain(problem, GOAL, Attempt(None, 0, "failed")) == -math.inf
    assert required_gain(problem, GOAL, 1.0, HORIZON, 0.25) == pytest.approx(0.75)          # min(3 m, 6 m) / 4
    assert required_gain(problem, np.array([1.0, 0.0]), 1.0, HORIZON, 0.25) == pytest.approx(0.25)


def test_a_warm_plan_that_gains_enough_is_kept_without_a_cold_solve():
    def never():
        raise AssertionError("the cold attempt must not be solved")
    warm = straight(0.0, 0.5)                                                              # gains 1.5 m >= 0.75
    assert restart_if_stalled(PLANNER, problem_with(), TIMES, GOAL, warm, never) is warm


def test_a_stalled_warm_plan_gives_way_to_a_verified_cold_plan_that_gains_more():
    warm = straight(0.0, 0.0)                                                              # waits: gains 0
    cold = straight(0.0, 1.0)                                                              # straight on: 3 m
    got = restart_if_stalled(PLANNER, problem_with(), TIMES, GOAL, warm, lambda: cold)
    np.testing.assert_array_equal(got.controls, cold.controls)
    assert got.iterations == warm.iterations + cold.iterations
    assert got.diagnostics["stalled"]["taken"] == "cold" and "the cold plan is taken" in got.message


def test_a_cold_plan_that_fails_the_exact_check_does_not_replace_a_verified_warm_plan():
    """A static box 1.5 m ahead: the straight cold plan runs into it, the waiting warm plan is clear."""
    problem = problem_with(obstacles=[box(1.5, -0.5, 2.0, 0.5)])
    warm, cold = straight(0.0, 0.0), straight(0.0, 1.0)
    got = restart_if_stalled(PLANNER, problem, TIMES, GOAL, warm, lambda: cold)
    np.testing.assert_array_equal(got.controls, warm.controls)
    assert got.diagnostics["stalled"]["taken"] == "warm"


def test_a_cold_plan_that_gains_too_little_more_does_not_replace_the_warm_plan():
    warm = straight(0.0, 0.2)                                                             # gains 0.6 m < 0.75
    cold = straight(0.0, 0.2 + 0.5 * MIN_EXTRA_GAIN / HORIZON)                            # gains 0.05 m more
    got = restart_if_stalled(PLANNER, problem_with(), TIMES, GOAL, warm, lambda: cold)
    np.testing.assert_array_equal(got.controls, warm.controls)


def test_a_warm_plan_that_fails_the_exact_check_is_returned_as_it_is():
    problem = problem_with(obstacles=[box(0.5, -0.5, 1.0, 0.5)])
    warm = straight(0.0, 0.2)                                             # stalled (0.6 m), and hits the box at 0.5 m
    got = restart_if_stalled(PLANNER, problem, TIMES, GOAL, warm, lambda: straight(0.0, 1.0))
    assert got is warm


def test_stall_fraction_outside_the_unit_interval_is_refused():
    with pytest.raises(PlannerError, match="stall_fraction"):
        NLPPlanner(stall_fraction=1.5)


def test_after_the_blocking_set_has_gone_the_planner_heads_for_the_goal():
    """The first replan detours around a person standing on the straight line; 0.5 s later the person has
    left. The second plan (warm start from the detour) must gain at least the stall threshold toward the goal,
    and a plan from rest with nothing in the way gains all a straight drive can: v_max * horizon less the
    speed-up."""
    planner = NLPPlanner(robot=ROBOT)
    stand = Occupancy.from_disks(TIMES, np.tile([1.6, 0.0], (len(TIMES), 1)), 0.5)
    first = planner.plan([0.0, 0.0, 0.0, 0.5], GOAL, humans=[stand], t0=0.0)
    assert first.ok
    k = round(0.5 / DT)
    state = first.states[k]
    second = planner.plan(state, GOAL, humans=[], t0=0.5)
    assert second.ok
    d0 = math.hypot(*(state[:2] - GOAL))
    gain = d0 - math.hypot(*(second.states[-1, :2] - GOAL))
    assert gain >= 0.25 * min(ROBOT.v_max * HORIZON, d0)


@pytest.mark.parametrize("restart", [True, False])
def test_the_planner_replaces_a_stalled_warm_plan_by_its_cold_solve(restart):
    """The planner's warm attempt made to return a verified plan that waits where it stands (gain 0): with
    restart_stalled the cold attempt is solved and its plan, which nothing blocks, gains at least the stall
    threshold (0.75 m) toward the goal 6 m ahead; without it the waiting plan comes back."""
    planner = NLPPlanner(robot=ROBOT, restart_stalled=restart)
    solve = planner._solve

    def stalled_warm(problem, times, name, ctx):
        if name == "warm":
            return Attempt(np.zeros((len(times) - 1, 2)), 3, "waits",
                           {"spline_positions": np.tile(problem.state[:2], (len(times), 1))})
        return solve(problem, times, name, ctx)

    planner._solve = stalled_warm
    problem = make_problem(ROBOT, [0.0, 0.0, 0.0, 0.0], GOAL)
    ctx = planner._prepare(problem, TIMES)
    got = planner._attempt(problem, TIMES, "warm", ctx)
    gain = target_gain(problem, GOAL, got)
    if restart:
        assert got.diagnostics["stalled"]["taken"] == "cold" and gain >= 0.75
    else:
        assert gain == 0.0 and "stalled" not in got.diagnostics
