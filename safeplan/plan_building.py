"""Turning controls into a `Plan`: the rollout and exact check of any controls (`build_plan`), and the braking
fallback (`braking_controls`, `braking_plan`) used when nothing verified safe is found."""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from .plan_result import Plan, PlanStatus
from .problem import Problem
from .robot import DubinsCar, rollout_unchecked
from .trajectory_check import check_trajectory


def braking_controls(speed: float, times, decel: float) -> np.ndarray:
    """Controls (N, 2) that brake from `speed` (m/s) at `decel` (m/s^2, inf = stop at once) along the heading.

    Each step's speed is the mean of the continuous deceleration over the step, so the rollout passes
    exactly through the positions of a continuous stop at the plan times; omega is 0.
    """
    t = np.asarray(times, dtype=float) - times[0]
    if math.isinf(decel):
        dist = np.zeros_like(t)
    else:
        stop = speed / decel
        tc = np.minimum(t, stop)
        dist = speed * tc - 0.5 * decel * tc ** 2
    v = np.diff(dist) / np.diff(t)
    return np.column_stack([np.clip(v, 0.0, None), np.zeros(len(v))])


def build_plan(robot: DubinsCar, problem: Problem, times, controls, status: PlanStatus, message: str,
               started: float, iterations: int, planner: str, diagnostics: dict | None = None,
               spacing: float = 0.02) -> Plan:
    """Roll out `controls` (N, 2) from problem.state over `times` (N+1,), check them exactly, and wrap a Plan.

    `started` is the perf_counter() value at the start of the planning call (for solve_time). If the
    status claims a verified plan (ok / fallback / braking) but the check fails, the status is not
    changed here: callers decide what to do with an unsafe candidate (see `Planner.plan`).
    """
    times = np.asarray(times, dtype=float)
    controls = robot.clip_controls(controls)
    check_started = time.perf_counter()
    report = check_trajectory(robot, problem, times, controls, spacing=spacing)
    poses = rollout_unchecked(problem.state[:3], controls, np.diff(times))
    speeds = np.concatenate([[problem.state[3]], controls[:, 0]])
    diag = dict(diagnostics or {})
    diag["check_time"] = time.perf_counter() - check_started
    diag["worst_time"] = report.worst_time
    diag["worst_set"] = report.worst_set
    return Plan(status=status, message=message, times=times, states=np.column_stack([poses, speeds]),
                controls=controls, solve_time=time.perf_counter() - started, iterations=int(iterations),
                clearance=report.clearance, collision_free=report.collision_free,
                human_clearance=report.human_clearance, obstacle_clearance=report.obstacle_clearance,
                planner=planner, diagnostics=diag)


def braking_plan(robot: DubinsCar, problem: Problem, times, decel: float, reason: str, started: float,
                 iterations: int = 0, planner: str = "", status: PlanStatus | None = None,
                 diagnostics: dict | None = None) -> Plan:
    """The braking fallback (decelerate at `decel` m/s^2 along the current heading, then stand), checked exactly.

    Status BRAKING when it is collision-free, INFEASIBLE when it is not, unless `status` is given
    (GOAL_BLOCKED, INFEASIBLE). The message starts with `reason` and says whether braking is safe.
    """
    controls = braking_controls(problem.state[3], times, decel)
    plan = build_plan(robot, problem, times, controls, PlanStatus.BRAKING, "", started, iterations, planner,
                      diagnostics)
    if plan.collision_free:
        tail = f"braking along the heading is collision-free (clearance {plan.clearance:.3f} m)"
        final = status or PlanStatus.BRAKING
    else:
        tail = (f"braking along the heading is NOT collision-free either (clearance {plan.clearance:.3f} m "
                f"against {plan.diagnostics['worst_set']} at t = {plan.diagnostics['worst_time']:.2f} s)")
        final = status or PlanStatus.INFEASIBLE
    return replace(plan, status=final, message=f"{reason}; {tail}")
