"""What every planner returns (`Plan`), the interface every planner follows (`Planner`), and what they share:
input validation, the exact shapely safety check of a trajectory, and the braking fallback.

A plan is executable as it stands: `controls[k]` = (v, omega) is held over [times[k], times[k+1]], and
`states` is the exact rollout of those controls from the given state (`DubinsCar` arcs), so the exact
check verifies precisely what the robot will do when it executes the plan open loop.

Time beyond an occupancy's range: a plan may look further ahead than a prediction reaches. Before
`occ.t_start` the first set is used and after `occ.t_end` the last set is held (for a growing prediction
that is the largest set it produced; a planner cannot know more than that). Between output times
`Occupancy.at` gives the union of the two neighbouring sets. An occupancy truncated by its grid's edge
(`truncated_from` at or before the horizon's end) is never planned against: the plan is the braking plan with
status `unsafe_prediction`.
"""
from __future__ import annotations

import abc
import math
import time
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from reach import Occupancy

from .errors import PlannerError, SafeplanError
from .robot import DubinsCar, rollout_unchecked, states_along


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


# -- problem validation ----------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Problem:
    """One validated planning query: state (4,), goal (2,), obstacles, their union, humans, t0 (s)."""

    state: np.ndarray
    goal: np.ndarray
    obstacles: tuple
    obstacle_union: BaseGeometry
    humans: tuple
    t0: float


def _check_polygon(geom, index: int) -> BaseGeometry:
    if not isinstance(geom, (Polygon, MultiPolygon)):
        raise PlannerError(f"obstacle {index} must be a shapely Polygon or MultiPolygon, got {type(geom).__name__}: "
                           f"{geom!r}")
    if geom.is_empty:
        raise PlannerError(f"obstacle {index} is an empty polygon")
    coords = shapely.get_coordinates(geom)
    if not np.all(np.isfinite(coords)):
        raise PlannerError(f"obstacle {index} has non-finite coordinates: {geom.wkt[:120]}")
    if not geom.is_valid:
        raise PlannerError(f"obstacle {index} is not a valid polygon ({shapely.is_valid_reason(geom)}): "
                           f"{geom.wkt[:120]}")
    if geom.area <= 0:
        raise PlannerError(f"obstacle {index} has zero area: {geom.wkt[:120]}")
    return geom


def make_problem(robot: DubinsCar, state, goal, obstacles=(), humans=(), t0: float = 0.0) -> Problem:
    """Validate a planning query; raises PlannerError naming the offending value.

    state (x, y, heading, speed) with speed in [0, v_max]; goal (x, y); obstacles: shapely polygons (a single
    geometry is accepted too); humans: `reach.Occupancy` objects (a single one is accepted too); t0 seconds.
    """
    x = robot.check_state(state, with_speed=True)
    try:
        g = np.asarray(goal, dtype=float)
    except (TypeError, ValueError):
        raise PlannerError(f"goal must be (x, y) numbers, got {goal!r}") from None
    if g.shape != (2,) or not np.all(np.isfinite(g)):
        raise PlannerError(f"goal must be a finite (x, y) pair, got {goal!r}")
    if isinstance(obstacles, BaseGeometry):
        obstacles = [obstacles]
    obstacles = tuple(_check_polygon(o, i) for i, o in enumerate(obstacles))
    if isinstance(humans, Occupancy):
        humans = [humans]
    humans = tuple(humans)
    for i, h in enumerate(humans):
        if not isinstance(h, Occupancy):
            raise PlannerError(f"human {i} must be a reach.Occupancy, got {type(h).__name__}: {h!r}")
    try:
        t0 = float(t0)
    except (TypeError, ValueError):
        raise PlannerError(f"t0 must be a number of seconds, got {t0!r}") from None
    if not math.isfinite(t0):
        raise PlannerError(f"t0 must be finite, got {t0!r}")
    union = shapely.union_all(obstacles) if obstacles else Polygon()
    return Problem(x, g, obstacles, union, humans, t0)


def truncated_predictions(problem: Problem, t_end: float) -> str:
    """Why the problem's occupancies cannot be planned against up to `t_end` (s): the people whose occupancy is
    truncated (`reach.Occupancy.truncated_from`) at or before t_end; "" when there are none."""
    cut = [f"human {i} (from t = {h.truncated_from:g} s)" for i, h in enumerate(problem.humans)
           if h.is_truncated_by(t_end)]
    if not cut:
        return ""
    return ("the predicted occupancy of " + ", ".join(cut) + " is truncated by its grid's edge inside the horizon "
            f"ending at t = {t_end:g} s (the person may be outside it): no plan can be verified safe")


def set_at(occ: Occupancy, t: float) -> BaseGeometry:
    """The occupancy's set at time t (s), holding the first set before its range and the last set after it."""
    if t <= occ.t_start:
        return occ.sets[0]
    if t >= occ.t_end:
        return occ.sets[-1]
    return occ.at(t)


# -- the exact check ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SafetyReport:
    """Result of `check_trajectory`: clearances in metres, the time (s) of the smallest one."""

    clearance: float
    human_clearance: tuple
    obstacle_clearance: float
    worst_time: float
    worst_set: str

    @property
    def collision_free(self) -> bool:
        return self.clearance >= 0.0


def _signed_window_distance(geom: BaseGeometry, chords, mids) -> np.ndarray:
    """Distance (m) from each chord (a LineString) to geom; minus the depth of the chord midpoint when they meet."""
    d = shapely.distance(geom, chords)
    hit = d <= 0
    if np.any(hit):
        d = d.copy()
        d[hit] = -shapely.distance(geom.boundary, mids[hit])
    return d


def check_trajectory(robot: DubinsCar, problem: Problem, times, controls, spacing: float = 0.02) -> SafetyReport:
    """Exact clearance of the robot disk along the trajectory of piecewise-constant `controls` from problem.state.

    times (N+1,) absolute s, controls (N, 2). The trajectory is resampled densely (steps of at most `spacing`
    metres, and at every plan and occupancy output time), so every dense window lies inside one plan step
    and one occupancy interval. Over each window the robot's centre stays within `sagitta` of the chord
    joining its ends (exact arc geometry), and the set that applies over the whole window is the one
    `Occupancy.at` gives strictly inside it (the union of the two neighbours). The clearance of a window is
    shapely's exact distance from the chord to that set minus the sagitta and the robot radius, so a
    non-negative clearance proves the disk never overlaps a set at its time.
    """
    times = np.asarray(times, dtype=float)
    controls = np.asarray(controls, dtype=float)
    steps = np.diff(times)
    lengths = controls[:, 0] * steps
    pieces = np.maximum(1, np.ceil(lengths / spacing).astype(int))
    # dense times: every step cut into `pieces` equal parts, plus every occupancy output time inside
    owner = np.repeat(np.arange(len(steps)), pieces)
    frac = (np.arange(len(owner)) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / np.repeat(pieces, pieces)
    dense = np.concatenate([times[owner] + frac * steps[owner], [times[-1]]])
    extra = [h.times[(h.times > times[0]) & (h.times < times[-1])] for h in problem.humans]
    if extra:
        dense = np.unique(np.concatenate([dense] + extra))
    k = np.clip(np.searchsorted(times, dense, side="right") - 1, 0, len(steps) - 1)
    pose = states_along(problem.state[:3], controls, steps, dense - times[k], k)
    a, b = pose[:-1, :2], pose[1:, :2]
    win_k = k[:-1]
    dur = np.diff(dense)
    arc = controls[win_k, 0] * dur
    turn = np.abs(controls[win_k, 1] * dur)
    sagitta = np.where(turn > 1e-12, arc * 2 * np.sin(turn / 4) ** 2 / np.maximum(turn, 1e-12), 0.0)
    chords = shapely.linestrings(np.stack([a, b], axis=1))
    mids = shapely.points((a + b) / 2)
    mid_t = (dense[:-1] + dense[1:]) / 2
    r = robot.radius

    def clearance_of(values):
        c = values - sagitta - r
        j = int(np.argmin(c))
        return float(c[j]), float(mid_t[j])

    results = []  # (clearance, time, name)
    if not problem.obstacle_union.is_empty:
        c, t = clearance_of(_signed_window_distance(problem.obstacle_union, chords, mids))
        results.append((c, t, "static obstacles"))
    human_clear = []
    for i, occ in enumerate(problem.humans):
        # window j lies in output interval [times[key-1], times[key]] (or before / after the range); there
        # Occupancy.at is the union of the two neighbouring sets, and the distance to a union is the smaller
        # of the two distances (no union needs to be computed)
        key = np.where(mid_t <= occ.t_start, 0,
                       np.where(mid_t >= occ.t_end, len(occ.times), np.searchsorted(occ.times, mid_t)))
        dist = np.full(len(mid_t), np.inf)
        for group in np.unique(key):
            sel = key == group
            neighbours = {min(max(int(group) - 1, 0), len(occ.times) - 1), min(int(group), len(occ.times) - 1)}
            for j in neighbours:
                geom = occ.sets[j]
                if not geom.is_empty:
                    dist[sel] = np.minimum(dist[sel], _signed_window_distance(geom, chords[sel], mids[sel]))
        c, t = clearance_of(dist)
        human_clear.append(c)
        results.append((c, t, f"human {i}"))
    obstacle_clear = results[0][0] if not problem.obstacle_union.is_empty else math.inf
    if not results:
        return SafetyReport(math.inf, (), math.inf, float(times[0]), "")
    worst = min(results, key=lambda x: x[0])
    return SafetyReport(worst[0], tuple(human_clear), obstacle_clear, worst[1], worst[2])


def start_overlaps(robot: DubinsCar, problem: Problem) -> str:
    """A message if the robot disk at the start state already overlaps a set at t0, else ''."""
    p = shapely.points(problem.state[:2])
    if not problem.obstacle_union.is_empty:
        d = float(shapely.distance(problem.obstacle_union, p))
        if d < robot.radius:
            return (f"the robot disk (radius {robot.radius} m) at ({problem.state[0]:.3f}, {problem.state[1]:.3f}) "
                    f"already overlaps a static obstacle (centre {d:.3f} m from it)")
    for i, occ in enumerate(problem.humans):
        g = set_at(occ, problem.t0)
        if g.is_empty:
            continue
        d = float(shapely.distance(g, p))
        if d < robot.radius:
            return (f"the robot disk (radius {robot.radius} m) at ({problem.state[0]:.3f}, {problem.state[1]:.3f}) "
                    f"already overlaps human {i}'s set at t0 = {problem.t0:g} s (centre {d:.3f} m from it)")
    return ""


def overlapped_humans(robot: DubinsCar, problem: Problem) -> list:
    """Indices of the people whose set at t0 the robot disk at the start state overlaps (centre closer than the
    radius to the set), in the order of `problem.humans`."""
    p = shapely.points(problem.state[:2])
    return [i for i, occ in enumerate(problem.humans)
            if not (g := set_at(occ, problem.t0)).is_empty and float(shapely.distance(g, p)) < robot.radius]


def overlaps_obstacle(robot: DubinsCar, problem: Problem) -> bool:
    """Whether the robot disk at the start state overlaps a static obstacle."""
    return (not problem.obstacle_union.is_empty
            and float(shapely.distance(problem.obstacle_union, shapely.points(problem.state[:2]))) < robot.radius)


def goal_blocked(robot: DubinsCar, problem: Problem) -> str:
    """A message if the robot cannot stand at the goal (its disk there overlaps a static obstacle), else ''."""
    if problem.obstacle_union.is_empty:
        return ""
    d = float(shapely.distance(problem.obstacle_union, shapely.points(problem.goal)))
    if d < robot.radius:
        return (f"the goal ({problem.goal[0]:.3f}, {problem.goal[1]:.3f}) is {d:.3f} m from a static obstacle, "
                f"closer than the robot radius {robot.radius} m: the robot cannot stand there")
    return ""


# -- building plans ----------------------------------------------------------------------------------------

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


# -- the interface ---------------------------------------------------------------------------------------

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
        n_steps = int(round(self.horizon / self.dt))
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
        n = int(round(self.horizon / self.dt))
        return t0 + self.dt * np.arange(n + 1)

    def reset(self) -> None:
        """Forget anything kept between calls (warm starts)."""

    def _attempt_names(self, problem: Problem) -> tuple:
        return ("solve",)

    def _prepare(self, problem: Problem, times: np.ndarray):
        """Work shared by all attempts of one call (e.g. distance grids); its result is passed to `_attempt`."""
        return None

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
        except Exception as exc:  # never let a library error escape: report it and brake
            context, names = None, ()
            failures.append(f"preparation failed: {type(exc).__name__}: {exc}")
        for i, name in enumerate(names):
            try:
                attempt = self._attempt(problem, times, name, context)
            except SafeplanError:
                raise
            except Exception as exc:  # a solver crash must not escape: it becomes a failed attempt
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
