"""The interface every planner follows (`Planner`, with the `Attempt`s a subclass produces): validation, the
impossible-start and blocked-goal checks, the attempts in order, the exact check of each, and the braking plan
when none passes, done the same way for every planner."""
from __future__ import annotations

import abc
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import PlannerError, SafeplanError
from .plan_building import braking_plan, build_plan
from .plan_result import Plan, PlanStatus
from .predicted_sets import truncated_predictions
from .problem import Problem, make_problem
from .robot import DubinsCar
from .start_checks import goal_blocked, overlaps_obstacle, start_overlaps


@dataclass
class Attempt:
    """What one planner attempt produced: controls (N, 2) over the plan times, or None with a reason."""

    controls: np.ndarray | None
    iterations: int = 0
    message: str = ""
    diagnostics: dict = field(default_factory=dict)


class Planner(abc.ABC):
    """The interface every planner follows: `plan(state, goal, obstacles=(), humans=(), t0=0.0) -> Plan`.

    Subclasses set `robot`, `horizon` (s), `dt` (s) and `brake_decel` (m/s^2) and implement `_attempt`
    (and optionally `_attempt_names`, `_accepted`, `_rejected`). `plan` does the rest the same way for
    every planner: validation, the impossible-start and blocked-goal checks, the attempts in order
    (status ok for the first, fallback for a later one), the exact check of each, and the braking plan
    when none passes (or the `fallback`'s plan, e.g. the evasive plan, when one is set). A planner may also
    override `plan` entirely; the closed loop only calls `plan`.
    """

    name: str = "planner"
    robot: DubinsCar
    horizon: float
    dt: float
    brake_decel: float = 1.0
    # what replaces braking when no attempt passes: an object with plan(problem, times, reason, started,
    # iterations, planner_name, diagnostics) -> Plan (`planners.evasive.EvasiveFallback`); None brakes. When it
    # also has exit_plan(problem, times, reason, started, iterations, planner_name) -> Plan, that replaces
    # braking when the robot already overlaps a person's set at the start (and no static obstacle)
    fallback = None

    def _set_robot_and_horizon(self, robot, horizon: float, dt: float) -> None:
        """Validate and store the robot (default DubinsCar()), horizon and step (s) and n_steps = horizon / dt."""
        from .robot import _positive_finite
        self.robot = robot if robot is not None else DubinsCar()
        if not isinstance(self.robot, DubinsCar):
            raise PlannerError(f"robot must be a DubinsCar, got {type(self.robot).__name__}")
        self.horizon = _positive_finite("horizon", horizon)
        self.dt = _positive_finite("dt", dt)
        n_steps = round(self.horizon / self.dt)
        if n_steps < 2 or abs(n_steps * self.dt - self.horizon) > 1e-9 * max(1.0, self.horizon):
            raise PlannerError(f"horizon ({horizon} s) must be a multiple (>= 2) of dt ({dt} s)")
        self.n_steps = n_steps

    def plan_times(self, t0: float) -> np.ndarray:
        """The plan's time grid from t0.

        Parameters
        ----------
        t0 : float
            The start time (s).

        Returns
        -------
        numpy.ndarray of float, shape (N+1,)
            t0, t0 + dt, ..., t0 + horizon (s), N = horizon / dt.
        """
        n = round(self.horizon / self.dt)
        return t0 + self.dt * np.arange(n + 1)

    def reset(self) -> None:
        """Forget anything kept between calls (warm starts)."""

    def _attempt_names(self, problem: Problem) -> tuple:
        return ("solve",)

    def _prepare(self, problem: Problem, times: np.ndarray):
        """Work shared by all attempts of one call (e.g. distance grids); its result is passed to `_attempt`."""

    @abc.abstractmethod
    def _attempt(self, problem: Problem, times: np.ndarray, name: str, context) -> Attempt:
        """Compute controls (N, 2) for `times`; return Attempt(None, ..., message) when it cannot."""

    def _accepted(self, problem: Problem, times: np.ndarray, attempt: Attempt, plan: Plan) -> None:
        """Called with the attempt that became the returned plan (e.g. to keep a warm start)."""

    def _rejected(self, problem: Problem) -> None:
        """Called when no attempt passed (e.g. to drop a warm start)."""

    def plan(self, state, goal, obstacles=(), humans=(), t0: float = 0.0) -> Plan:
        """Plan from `state` toward `goal` avoiding `obstacles` and `humans` from time `t0`.

        Never raises for a hard or impossible situation (that is a non-ok Plan); raises PlannerError for invalid
        input.

        Parameters
        ----------
        state : array_like of float, shape (4,)
            The robot state (x, y, heading, speed) in m, m, rad, m/s, with speed in [0, v_max].
        goal : array_like of float, shape (2,)
            The goal position (x, y) (m), finite.
        obstacles : sequence of shapely.geometry.Polygon or MultiPolygon, optional
            Static obstacles (m), each valid, non-empty, finite and of positive area; a single geometry is accepted.
        humans : sequence of reach.Occupancy, optional
            The predicted occupancy of each person (m, s); a single one is accepted. Before its first time the
            first set is held, after its last time the last set.
        t0 : float, optional
            The start time (s, the occupancies' clock), default 0.

        Returns
        -------
        Plan
            A plan over [t0, t0 + horizon]. Its status is `ok` or `fallback` for a verified planner trajectory;
            otherwise the braking plan (or the `fallback` object's plan) with status `unsafe_prediction` (an
            occupancy truncated inside the horizon), `escape` (the robot already overlaps a person's set: the
            `fallback`'s exit plan), `infeasible` (the robot already overlaps a set and braking is the best exit,
            or braking is not collision-free either), `goal_blocked`, `braking` or `evasive`, and a message saying
            why.

        Raises
        ------
        PlannerError
            Naming the offending value, for an invalid state, goal, obstacle, occupancy or t0.
        """
        started = time.perf_counter()
        problem = make_problem(self.robot, state, goal, obstacles, humans, t0)
        times = self.plan_times(problem.t0)
        truncated = truncated_predictions(problem, times[-1])
        if truncated:
            self._rejected(problem)
            return braking_plan(self.robot, problem, times, self.brake_decel, truncated, started, planner=self.name,
                                status=PlanStatus.UNSAFE_PREDICTION)
        overlap = start_overlaps(self.robot, problem)
        if overlap:
            self._rejected(problem)
            if (self.fallback is not None and hasattr(self.fallback, "exit_plan")
                    and not overlaps_obstacle(self.robot, problem)):
                return self.fallback.exit_plan(problem, times, overlap, started, 0, self.name)
            return braking_plan(self.robot, problem, times, self.brake_decel, overlap + ": no collision-free plan "
                                "exists", started, planner=self.name, status=PlanStatus.INFEASIBLE)
        blocked = goal_blocked(self.robot, problem)
        if blocked:
            self._rejected(problem)
            return braking_plan(self.robot, problem, times, self.brake_decel, blocked, started, planner=self.name,
                                status=PlanStatus.GOAL_BLOCKED)
        failures, iterations, attempts_diag = [], 0, {}
        try:
            context = self._prepare(problem, times)
            names = self._attempt_names(problem)
        except SafeplanError:
            raise
        except Exception as exc:  # noqa: BLE001 -- never let a library error escape: report it and brake
            context, names = None, ()
            failures.append(f"preparation failed: {type(exc).__name__}: {exc}")
        for i, name in enumerate(names):
            try:
                attempt = self._attempt(problem, times, name, context)
            except SafeplanError:
                raise
            except Exception as exc:  # noqa: BLE001 -- a solver crash must not escape: it becomes a failed attempt
                attempt = Attempt(None, 0, f"{type(exc).__name__}: {exc}")
            iterations += attempt.iterations
            attempts_diag[name] = dict(attempt.diagnostics, iterations=attempt.iterations, message=attempt.message)
            if attempt.controls is None:
                failures.append(f"{name}: {attempt.message}")
                continue
            status = PlanStatus.OK if i == 0 else PlanStatus.FALLBACK
            msg = attempt.message or f"{name} succeeded"
            if i > 0:
                msg = "; ".join(failures) + f"; then {msg}"
            plan = build_plan(self.robot, problem, times, attempt.controls, status, msg, started, iterations,
                              self.name, dict(attempt.diagnostics, attempts=attempts_diag, attempt=name))
            if plan.collision_free:
                self._accepted(problem, times, attempt, plan)
                return plan
            failures.append(f"{name}: the plan failed the exact check (clearance {plan.clearance:.3f} m against "
                            f"{plan.diagnostics['worst_set']} at t = {plan.diagnostics['worst_time']:.2f} s)")
        self._rejected(problem)
        reason = "no planner attempt gave a verified plan (" + "; ".join(failures) + ")"
        if self.fallback is not None:
            return self.fallback.plan(problem, times, reason, started, iterations, self.name,
                                      diagnostics={"attempts": attempts_diag})
        return braking_plan(self.robot, problem, times, self.brake_decel, reason, started, iterations, self.name,
                            diagnostics={"attempts": attempts_diag})
