"""The NLP planner's stalled warm start: a verified warm plan that gains little toward the target is compared with
a cold solve, and the cold plan is taken when it is verified and gains more.

The warm start (the previous solution shifted) keeps the receding horizon on the side of a group of people it
chose earlier: after the way ahead clears, the warm solution still bends around where the people were and the
robot goes on detouring (on the recorded crowds, verified plans that ended no nearer the target than the robot
was were about a third of the replans of the episodes that ran out of time). IPOPT finds a local optimum; the
cold attempt starts from the least-colliding of the straight and via-point guesses and finds the direct way
once it is free.

A warm plan is stalled when its spline's end is less than

    required = min(`stall_fraction` * v_max * horizon, `stall_fraction` * d0)

nearer the target than the robot is now (d0: the robot's distance to the target). For a stalled warm plan that
passes the exact check, the cold attempt is solved too; its plan replaces the warm one when it passes the exact
check as well and ends at least `MIN_EXTRA_GAIN` m nearer the target. A warm plan that fails the exact check
is returned as it is (the planner's cold attempt comes next anyway). Either way the returned plan is verified
again by the planner (`Planner.plan`): this only chooses between two verified plans.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..plan import Attempt, Problem, check_trajectory

#: m: how much nearer the target the cold plan must end than the stalled warm one to replace it
MIN_EXTRA_GAIN = 0.1


def target_gain(problem: Problem, target, attempt: Attempt) -> float:
    """How much nearer the target (m) the end of the attempt's spline is than the robot is now; -inf without
    positions (a failed attempt, or one without a spline).

    Parameters
    ----------
    problem : safeplan.plan.Problem
        The query (its state gives the start).
    target : array_like of float, shape (2,)
        The point the NLP aims at (m).
    attempt : safeplan.planner_base.Attempt
        An attempt whose diagnostics hold "spline_positions" (N+1, 2), m.

    Returns
    -------
    float
        d0 - d_end (m), positive for progress.
    """
    pos = attempt.diagnostics.get("spline_positions") if attempt.controls is not None else None
    if pos is None:
        return -math.inf
    target = np.asarray(target, dtype=float)
    return float(np.hypot(*(problem.state[:2] - target)) - np.hypot(*(np.asarray(pos)[-1] - target)))


def required_gain(problem: Problem, target, v_max: float, horizon: float, stall_fraction: float) -> float:
    """The gain (m) below which a warm plan is stalled: min(stall_fraction v_max horizon, stall_fraction d0)."""
    d0 = float(np.hypot(*(problem.state[:2] - np.asarray(target, dtype=float))))
    return stall_fraction * min(v_max * horizon, d0)


def restart_if_stalled(planner, problem: Problem, times, target, warm: Attempt, solve_cold) -> Attempt:
    """The warm attempt, or the cold one when the warm plan is stalled and the cold plan is verified and gains
    more (module docstring).

    Parameters
    ----------
    planner : safeplan.NLPPlanner
        The planner (robot, horizon, `stall_fraction`).
    problem : safeplan.plan.Problem
        The query.
    times : numpy.ndarray of float, shape (N+1,)
        The plan times (s).
    target : array_like of float, shape (2,)
        The point the NLP aims at (m).
    warm : safeplan.planner_base.Attempt
        The warm attempt's result.
    solve_cold : callable
        Called with no arguments: the cold attempt's result (an `Attempt`).

    Returns
    -------
    safeplan.planner_base.Attempt
        `warm`, or the cold attempt with the iterations of both and a message that says why.
    """
    if warm.controls is None:
        return warm
    gain = target_gain(problem, target, warm)
    need = required_gain(problem, target, planner.robot.v_max, planner.horizon, planner.stall_fraction)
    if gain >= need:
        return warm
    if check_trajectory(planner.robot, problem, times, warm.controls).clearance < 0:
        return warm
    cold = solve_cold()
    cold_gain = target_gain(problem, target, cold)
    note = (f"; the warm plan gained {gain:.2f} m toward the target (less than {need:.2f} m): a cold start "
            f"was solved too")
    if cold_gain < gain + MIN_EXTRA_GAIN or \
            check_trajectory(planner.robot, problem, times, cold.controls).clearance < 0:
        diag = dict(warm.diagnostics, stalled={"warm_gain": gain, "cold_gain": cold_gain, "taken": "warm"})
        return replace(warm, iterations=warm.iterations + cold.iterations, diagnostics=diag,
                       message=warm.message + note + (f" and gained {cold_gain:.2f} m, or failed the exact "
                                                      "check: the warm plan is kept"))
    diag = dict(cold.diagnostics, stalled={"warm_gain": gain, "cold_gain": cold_gain, "taken": "cold"})
    return replace(cold, iterations=warm.iterations + cold.iterations, diagnostics=diag,
                   message=cold.message + note + f" and gains {cold_gain:.2f} m: the cold plan is taken")
