"""Turning toward a direction first: the unicycle can turn on the spot, which a flat-output or spline planner
that leaves along the current heading cannot express.

`turn_controls` brakes along an arc while turning as fast as the car allows (turning needs no speed), so the
heading reaches the wanted direction at the earliest whole plan step. `turn_then` uses it for the "turn"
attempt of both planners: turn until the target lies within `max_bearing` of the heading, then run the
planner's own solve from the turned state for the rest of the horizon. Nothing here is a plan by itself:
the joined controls go through the planner template's exact check like every attempt.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..plan import Attempt, Problem, braking_controls
from ..robot import DubinsCar, rollout_unchecked

TURN_FIRST_BEARING = 0.75 * math.pi  # rad: a target farther than this off the heading is "behind" the robot


def bearing_to(state, target) -> float:
    """Angle (rad, in [-pi, pi]) from the heading of `state` (x, y, heading, ...) to the point `target` (x, y)."""
    d = np.asarray(target, dtype=float) - np.asarray(state[:2], dtype=float)
    if math.hypot(d[0], d[1]) < 1e-9:
        return 0.0
    return math.remainder(math.atan2(d[1], d[0]) - float(state[2]), 2 * math.pi)


def turn_controls(robot: DubinsCar, speed: float, turn: float, dt: float, decel: float) -> np.ndarray:
    """Controls (k, 2) that change the heading by `turn` rad (positive: counter-clockwise) as fast as possible.

    k = ceil(|turn| / (omega_max dt)) whole steps of dt seconds at the constant turn rate turn / (k dt)
    (|omega| <= omega_max), while the speed brakes from `speed` m/s at `decel` m/s^2 (inf: stops at once) as
    in `braking_controls`; once stopped the car turns on the spot. k = 0 for a turn of (almost) zero.
    """
    k = int(math.ceil(abs(turn) / (robot.omega_max * dt) - 1e-9))
    if k <= 0:
        return np.zeros((0, 2))
    v = braking_controls(speed, dt * np.arange(k + 1), decel)[:, 0]
    return np.column_stack([v, np.full(k, turn / (k * dt))])


def turn_then(robot: DubinsCar, problem: Problem, times: np.ndarray, target, decel: float, solve,
              max_bearing: float = 0.25 * math.pi) -> Attempt:
    """The "turn first" attempt: turn until `target` (x, y) lies within `max_bearing` rad of the heading, the
    shorter way round, then `solve(sub_problem, sub_times) -> Attempt` from the turned state.

    times (N+1,) are the plan times; the sub-problem starts at times[k] after the k turning steps with the
    turned state, and its solution (over the planner's whole horizon from there) is cut to the N - k steps
    that are left. Returns an Attempt with the joined controls (N, 2), or None with the reason.
    """
    bearing = bearing_to(problem.state, target)
    if abs(bearing) <= max_bearing:
        return Attempt(None, 0, f"the target is within {math.degrees(max_bearing):.0f} deg of the heading")
    n = len(times) - 1
    dt = float(times[1] - times[0])
    turn = math.copysign(abs(bearing) - max_bearing, bearing)
    prefix = turn_controls(robot, float(problem.state[3]), turn, dt, decel)
    k = min(len(prefix), n)
    prefix = prefix[:k]
    diag = {"turn": turn, "turn_steps": k}
    if k >= n:
        return Attempt(prefix, 0, f"turning {math.degrees(turn):.0f} deg toward the target takes the whole "
                                  f"horizon", diag)
    pose = rollout_unchecked(problem.state[:3], prefix, np.full(k, dt))[-1]
    speed = float(prefix[-1, 0]) if k else float(problem.state[3])
    sub = replace(problem, state=np.r_[pose, min(max(speed, 0.0), robot.v_max)], t0=float(times[k]))
    sub_times = times[k] + (times - times[0])
    inner = solve(sub, sub_times)
    diag.update(inner.diagnostics, turn=turn, turn_steps=k, turn_t0=sub.t0)
    if inner.controls is None:
        return Attempt(None, inner.iterations, f"after turning {math.degrees(turn):.0f} deg: {inner.message}", diag)
    controls = np.vstack([prefix, np.asarray(inner.controls)[:n - k]])
    return Attempt(controls, inner.iterations, f"turned {math.degrees(turn):.0f} deg in {k * dt:.1f} s, then "
                                               f"{inner.message}", diag)
