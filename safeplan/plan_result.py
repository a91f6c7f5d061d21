"""What every planner returns: the `Plan` (a timed trajectory, how it was found and how safe it is) and its
`PlanStatus`.

A plan is executable as it stands: `controls[k]` = (v, omega) is held over [times[k], times[k+1]], and
`states` is the exact rollout of those controls from the given state (`DubinsCar` arcs), so the exact
check (`safeplan.trajectory_check`) verifies precisely what the robot will do when it executes the plan open loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from .robot import states_along


class PlanStatus(str, Enum):
    """How a plan came about. `ok` and `fallback` carry a planner trajectory that passed the exact check.

    A `str` enum: each member equals its value ("ok", "fallback", ...), which is what `Plan.to_dict` and
    episode files store.

    Attributes
    ----------
    OK : str
        "ok": the planner's first attempt, verified collision-free.
    FALLBACK : str
        "fallback": the first attempt failed; a later attempt (a cold-start retry) succeeded and was verified.
    BRAKING : str
        "braking": the planner found nothing safe; the trajectory is the braking plan, verified safe.
    GOAL_BLOCKED : str
        "goal_blocked": the goal lies inside a static obstacle; the trajectory is the braking plan.
    INFEASIBLE : str
        "infeasible": nothing verified safe exists here (e.g. the robot already overlaps a set); the trajectory
        is the braking plan and it is NOT collision-free.
    UNSAFE_PREDICTION : str
        "unsafe_prediction": a person's occupancy is truncated (cut by its grid's edge) at a time inside the
        horizon, so no plan can be verified against it; the trajectory is the braking plan, checked only
        against the cut sets.
    EVASIVE : str
        "evasive": no attempt gave a verified plan; the trajectory is the evasive plan (the simple motion
        keeping farthest from the sets, `planners.evasive`); `collision_free` says whether it is verified safe
        over the horizon.
    ESCAPE : str
        "escape": the robot disk already overlaps a person's set at t0; the trajectory is the exit plan (the
        simple motion that gets the disk out of the predicted sets soonest, `planners.evasive`), which never
        enters a static obstacle or another person's set at t0. It is NOT collision-free (it starts inside).
    """

    OK = "ok"                      # the planner's first attempt, verified collision-free
    FALLBACK = "fallback"          # the first attempt failed; a cold-start retry succeeded and was verified
    BRAKING = "braking"            # the planner found nothing safe; this is the braking plan, verified safe
    GOAL_BLOCKED = "goal_blocked"  # the goal lies inside a static obstacle; this is the braking plan
    INFEASIBLE = "infeasible"      # nothing verified safe exists here (e.g. the robot already overlaps a set);
                                   # the trajectory is the braking plan and it is NOT collision-free
    UNSAFE_PREDICTION = "unsafe_prediction"  # a person's occupancy is truncated (cut by its grid's edge) at a
                                   # time inside the horizon, so no plan can be verified against it; the
                                   # trajectory is the braking plan, checked only against the cut sets
    EVASIVE = "evasive"            # no attempt gave a verified plan; this is the evasive plan (the simple motion
                                   # keeping farthest from the sets, `planners.evasive`); collision_free says
                                   # whether it is verified safe over the horizon
    ESCAPE = "escape"              # the robot already overlaps a person's set at t0; this is the exit plan (out of
                                   # the sets soonest, `planners.evasive`); NOT collision-free

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True, eq=False)
class Plan:
    """A timed trajectory over the planning horizon, with how it was found and how safe it is.

    Planners build it (`Planner.plan`); it is frozen.

    Parameters
    ----------
    status : PlanStatus
        How the plan came about.
    message : str
        What happened, in words (the failed attempts and why, for a non-ok plan).
    times : numpy.ndarray of float, shape (N+1,)
        Absolute times (s), times[0] = t0.
    states : numpy.ndarray of float, shape (N+1, 4)
        (x, y, heading, speed) in m, m, rad, m/s; states[0] is the given state and states[k, 3] for k >= 1 is
        the speed held over the step ending at times[k].
    controls : numpy.ndarray of float, shape (N, 2)
        (v, omega) in m/s, rad/s, held over [times[k], times[k+1]].
    solve_time : float
        Wall time of the whole `plan` call (s): validation, distance grids, solver, checks.
    iterations : int
        Solver iterations spent in the call (NLP: IPOPT iterations; spline planner: candidates scored).
    clearance : float
        Exact minimum over the continuous trajectory of the distance (m) between the robot disk and every set
        at its time (the people's occupancies and the static obstacles); negative when they overlap.
    collision_free : bool
        Whether clearance >= 0 (the exact check passed).
    human_clearance : tuple of float, optional
        The same minimum per person (m), in the order given to `plan`.
    obstacle_clearance : float, optional
        The same minimum over the static obstacles (m); inf when there are none.
    planner : str, optional
        The name of the planner that made the plan.
    diagnostics : dict, optional
        Planner-specific details (per-attempt iterations and messages, the worst set and time, ...); not in
        `to_dict`.
    """

    status: PlanStatus
    message: str
    times: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    solve_time: float
    iterations: int
    clearance: float
    collision_free: bool
    human_clearance: tuple = ()
    obstacle_clearance: float = math.inf
    planner: str = ""
    diagnostics: dict = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        """A planner trajectory that passed the exact check (status ok or fallback)."""
        return self.status in (PlanStatus.OK, PlanStatus.FALLBACK) and self.collision_free

    @property
    def safe(self) -> bool:
        """Whether executing this plan is verified collision-free (true for ok plans and safe braking plans)."""
        return self.collision_free

    @property
    def horizon(self) -> float:
        """Duration covered by the plan, seconds."""
        return float(self.times[-1] - self.times[0])

    def control_at(self, t: float) -> np.ndarray:
        """The control held at absolute time t: the last one after the end, the first before the start.

        Parameters
        ----------
        t : float
            Absolute time (s).

        Returns
        -------
        numpy.ndarray of float, shape (2,)
            (v, omega) in m/s, rad/s (a copy).
        """
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.controls) - 1))
        return self.controls[k].copy()

    def state_at(self, t: float) -> np.ndarray:
        """The exact pose at absolute time t, on the Dubins arcs of the plan's controls.

        Parameters
        ----------
        t : float
            Absolute time (s); clipped to [times[0], times[-1]].

        Returns
        -------
        numpy.ndarray of float, shape (3,)
            (x, y, heading) in m, m, rad.
        """
        t = float(np.clip(t, self.times[0], self.times[-1]))
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.controls) - 1))
        steps = np.diff(self.times)
        return states_along(self.states[0, :3], self.controls, steps, [t - self.times[k]], [k])[0]

    def to_dict(self) -> dict:
        """A JSON-ready summary (arrays as lists, no diagnostics).

        Returns
        -------
        dict
            status (its string value), message, planner, times, states, controls, solve_time, iterations,
            clearance, collision_free, human_clearance, obstacle_clearance.
        """
        return {"status": self.status.value, "message": self.message, "planner": self.planner,
                "times": self.times.tolist(), "states": self.states.tolist(), "controls": self.controls.tolist(),
                "solve_time": self.solve_time, "iterations": self.iterations, "clearance": self.clearance,
                "collision_free": self.collision_free, "human_clearance": list(self.human_clearance),
                "obstacle_clearance": self.obstacle_clearance}
