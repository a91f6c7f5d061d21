"""`SplinePlanner`: the third-order spline planner of Bansal et al. (2019), vectorised over thousands of candidates.

Each candidate joins the current state (x0, y0, heading th0, speed v0) to a waypoint (xg, yg, thg, speed 0)
with cubic x(p), y(p) and a cubic time warp p(s), s = t / t_f. In the robot's frame (start at the origin,
heading 0) and with f = v0 + |waypoint|:

    x(p) = a1 p^3 + b1 p^2 + c1 p + d1,  d1 = 0, c1 = f,            a1 = f cos thg - 2 xg + c1, b1 = 3 xg - f cos thg - 2 c1
    y(p) = a2 p^3 + b2 p^2 + c2 p + d2,  d2 = 0, c2 = 0 (sin 0),    a2 = f sin thg - 2 yg,      b2 = 3 yg - f sin thg
    p(s) = a3 s^3 + b3 s^2 + c3 s,       c3 = t_f v0 / f,           a3 = t_f vg / f + c3 - 2,   b3 = 1 - c3 - a3

so x, y and the heading match at both ends, the speed is v0 at the start and vg = 0 at the waypoint.
Time scaling: speed and turn rate scale with 1 / t_f (and c3 with t_f), so t_f is set by the fixed-point
iteration t_f <- max(t_f max v / v_max, t_f max |omega| / omega_max, min_duration), starting from the horizon;
candidates needing more than the horizon (or whose time warp would run backwards, c3 > 3) are dropped.
After t_f the robot stands at the waypoint until the end of the horizon (and is checked there too).

Cruising candidates (`spline_cruise`) end at speed v_end = v_max instead (p'(1) = t_f v_end / f in the warp)
and drive straight on after t_f; arc candidates (`spline_arcs`) are exact Dubins motions (two arcs, the speed
going from v0 to the arc's at a bounded rate); the rest of the previous plan (`spline_memory`) is one more candidate.

Every candidate is evaluated at the plan times against the collision grids (`collision.CollisionGrids`:
the humans' sets at each sample time and the static obstacles); its cost is the distance of its end to the
goal, the mean distance of its samples to the goal (progress), and the means over its samples of hinge-squared
obstacle and prediction terms inside a comfort band (goal distances are measured around the static obstacles,
`geodesic.GoalDistance`, as Bansal et al. do with fast marching); the cheapest candidate that is collision-free on the grids is
executed through `tracking.controls_through` and verified exactly like every plan.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import PlannerError
from ..plan import Attempt, Planner, Problem
from ..robot import DubinsCar, _positive_finite
from .collision import CollisionModel
from .evasive import EvasiveFallback
from .extension import ExtendsPredictions, check_beyond_prediction
from .geodesic import GoalGuide
from .goal_disk import goal_gap, goal_waypoints
from .spline_arcs import ARC_BINS, SLOW_ARC_BINS, arc_controls, arc_positions
from .spline_cruise import cruise_waypoints
from .spline_curves import ThirdOrderSplines
from .spline_memory import PreviousPlan
from .spline_waypoints import waypoint_grid
from .tracking import controls_through
from .turning import TURN_FIRST_BEARING, bearing_to, turn_then

__all__ = ["SplinePlanner", "waypoint_grid"]


_DURATION_TABLES: dict = {}  # shared by planners with the same robot, horizon and grid


class SplinePlanner(ThirdOrderSplines, ExtendsPredictions, Planner):
    """Sampling planner over third-order splines (Bansal et al. 2019); see the module docstring.

    Call `plan` (the `Planner` interface). The candidates join the current state to the waypoints of
    `waypoint_grid` (16 x 19 x 16 = 4864 by default), spread over the distance the robot can cover in the horizon,
    and stop there; the cruising candidates (`spline_cruise`, 394 of 832) reach their waypoints at full speed and
    drive straight on; the arc candidates (`spline_arcs`, 1242: two circular arcs at full or half speed, reached
    from the current speed at `arc_accel`); the goal itself at 9 headings when it is within reach; and the rest of
    the previous plan (`spline_memory`). Shortest durations are tabulated per start speed (13 bins) at
    construction (shared between planners with the same robot, horizon and grid).

    Parameters
    ----------
    robot : safeplan.DubinsCar or None, optional
        The robot (limits, radius); None (default) uses `DubinsCar()`.
    horizon : float, optional
        Planning horizon (s), default 3; a multiple (>= 2) of `dt`.
    dt : float, optional
        Plan step (s), default 0.1.
    n_distance : int, optional
        Distance bins of the waypoint grid (>= 2), default 16.
    n_bearing : int, optional
        Bearing bins of the waypoint grid (>= 2), default 19.
    n_heading : int, optional
        Heading bins of the waypoint grid (>= 2), default 16.
    min_duration : float, optional
        The shortest spline (s), positive; default 1.5.
    grid_size : int, optional
        Nodes per side of each sample's distance grid of the people's sets (`collision.CollisionModel`);
        default 41.
    obstacle_grid_size : int, optional
        Nodes per side of the static obstacles' distance grid; default 81.
    human_speed : float, optional
        How fast a set may move between samples (m/s), for the between-sample margin; default 0.6, >= 0.
    buffer : float, optional
        Extra clearance (m) beyond the margins; default 0.02, >= 0.
    brake_decel : float, optional
        Deceleration of the braking fallback (m/s^2), positive (inf: stop at once); default 1.
    comfort : float, optional
        Band (m) beyond the required clearance in which the obstacle and prediction costs act; default 0.3, >= 0.
    w_goal : float, optional
        Weight of the candidate's final distance to the goal (measured around the static obstacles); default 1.
    w_progress : float, optional
        Weight of the mean distance of its samples to the goal; default 1.
    w_obstacle : float, optional
        Weight of the mean over the samples of the hinge-squared shortfall of obstacle clearance within the comfort
        band (m^2); default 20.
    w_human : float, optional
        Weight of the mean hinge-squared shortfall of clearance from the predicted sets within the comfort band;
        default 20. (Means, not sums: a candidate that skirts a set all along costs at most w comfort^2 = 1.8 m of
        goal distance at the defaults, so the way past a person beats a wide detour.)
    w_turn : float, optional
        Weight of the waypoint's heading change |thg| (rad); default 0.02. All weights are >= 0.
    feasibility_samples : int, optional
        Samples per candidate for the speed and turn-rate bounds (>= 2), default 21.
    n_checked : int, optional
        How many of the best candidates are tried against the exact check before braking (>= 1), default 5.
    turn_first : bool, optional
        Add the attempt that turns toward the goal first (`turning.turn_then`; the first attempt when the goal
        is behind the robot); default True.
    evasive : bool, optional
        When no attempt gives a verified plan, return the evasive plan (`evasive.EvasiveFallback`, status
        `evasive`) instead of braking; default True.
    beyond_prediction : str, optional
        What the plan is checked against after a prediction ends (default "extend"): see
        `extension.ExtendsPredictions`.
    extend_by : float, optional
        How far (s) "extend" carries a prediction on (default 0.5): see `extension.ExtendsPredictions`.
    cruise : bool, optional
        Add the cruising candidates (`spline_cruise`: splines that end at v_max and drive straight on to the
        horizon's end), default True: without them every candidate ends at rest and the robot never holds full
        speed.
    arcs : bool, optional
        Add the arc candidates (`spline_arcs`: two circular arcs at full or half speed, 972 + 270), default True.
    arc_accel : float, optional
        How fast (m/s^2) an arc candidate's speed goes from the current one to its own, positive (inf: at once);
        default 2.
    keep_previous : bool, optional
        Add the rest of the last accepted plan as a candidate (`spline_memory`), default True.
    goal_tolerance : float, optional
        Distance (m) from the goal within which the robot has arrived (the closed loop ends there; the scenario's
        `robot.goal_tolerance`); default 0 (the goal point). With a positive tolerance the goal costs count a
        sample's distance to the goal disk, zero from a candidate's first sample inside the disk on (what the
        candidate does after arriving does not matter), and candidates that drive through the goal disk without
        stopping at its centre are added (`goal_waypoints`): a spline ending at rest on the goal slows down over
        its last metre and, replanned every half second, creeps toward the goal for seconds (`goal_disk`).

    Raises
    ------
    PlannerError
        Naming the offending value, for a non-positive or non-finite horizon, dt or min_duration, a horizon that
        is not a multiple of dt, a bin or sample count below its minimum, or a negative speed, buffer, comfort,
        weight or deceleration.
    """

    name = "spline"

    def __init__(self, robot: DubinsCar | None = None, horizon: float = 3.0, dt: float = 0.1,
                 n_distance: int = 16, n_bearing: int = 19, n_heading: int = 16, min_duration: float = 1.5,
                 grid_size: int = 41, obstacle_grid_size: int = 81, human_speed: float = 0.6,
                 buffer: float = 0.02, brake_decel: float = 1.0, comfort: float = 0.3,
                 w_goal: float = 1.0, w_progress: float = 1.0, w_obstacle: float = 20.0, w_human: float = 20.0,
                 w_turn: float = 0.02, feasibility_samples: int = 21, n_checked: int = 5,
                 turn_first: bool = True, evasive: bool = True, goal_tolerance: float = 0.0,
                 cruise: bool = True, arcs: bool = True, arc_accel: float = 2.0, keep_previous: bool = True,
                 beyond_prediction: str = "extend",
                 extend_by: float = 0.5):
        self._set_robot_and_horizon(robot, horizon, dt)
        self.beyond_prediction, self.extend_by = check_beyond_prediction(beyond_prediction, extend_by)
        self.goal_tolerance = _positive_finite("goal_tolerance", goal_tolerance, allow_zero=True)
        self.turn_first = bool(turn_first)
        for name, value in (("n_distance", n_distance), ("n_bearing", n_bearing), ("n_heading", n_heading),
                            ("feasibility_samples", feasibility_samples), ("n_checked", n_checked)):
            if int(value) != value or value < 2 - (name == "n_checked"):
                raise PlannerError(f"{name} must be an integer >= 2, got {value!r}")
        self.min_duration = _positive_finite("min_duration", min_duration)
        self.brake_decel = float(brake_decel) if math.isinf(float(brake_decel)) else _positive_finite(
            "brake_decel", brake_decel)
        self.comfort = _positive_finite("comfort", comfort, allow_zero=True)
        self.weights = {"goal": w_goal, "progress": w_progress, "obstacle": w_obstacle, "human": w_human,
                        "turn": w_turn}
        for k, v in self.weights.items():
            _positive_finite(f"w_{k}", v, allow_zero=True)
        self.n_checked = int(n_checked)
        self.collision = CollisionModel(self.robot, self.horizon, self.dt, int(grid_size), int(obstacle_grid_size),
                                        _positive_finite("human_speed", human_speed, allow_zero=True),
                                        _positive_finite("buffer", buffer, allow_zero=True))
        # the cubic time warp's speed peaks at 1.5 times its mean: a waypoint farther than v_max T / 1.5 cannot
        # be reached within the horizon T
        reach = self.robot.v_max * self.horizon / 1.5
        self.waypoints = waypoint_grid(reach, int(n_distance), int(n_bearing), int(n_heading))
        self._s = np.linspace(0.0, 1.0, int(feasibility_samples))
        self._offsets = self.dt * np.arange(self.n_steps + 1)
        self._speed_bins = np.linspace(0.0, self.robot.v_max, 13)
        key = (self.robot.v_max, self.robot.omega_max, self.horizon, self.min_duration, int(n_distance),
               int(n_bearing), int(n_heading), int(feasibility_samples))
        if key not in _DURATION_TABLES:
            _DURATION_TABLES[key] = np.stack([self.durations(*self.coefficients(self.waypoints, v), v)
                                              for v in self._speed_bins])
        self._duration_table = _DURATION_TABLES[key]  # (speed bins, M) shortest durations, s (inf: infeasible)
        self.cruise = bool(cruise)
        self.cruise_waypoints = cruise_waypoints(self.horizon, self.robot.v_max) if self.cruise else np.zeros((0, 3))
        ckey = key + ("cruise",)
        if self.cruise and ckey not in _DURATION_TABLES:  # cruising candidates end at v_max
            vmax = np.full(len(self.cruise_waypoints), self.robot.v_max)
            _DURATION_TABLES[ckey] = np.stack([
                self.durations(*self.coefficients(self.cruise_waypoints, v), v, v_end=vmax)
                for v in self._speed_bins])
        self._cruise_table = _DURATION_TABLES.get(ckey, np.zeros((len(self._speed_bins), 0)))
        reachable = np.isfinite(self._cruise_table).any(axis=0)  # drop those feasible from no start speed
        self.cruise_waypoints, self._cruise_table = self.cruise_waypoints[reachable], self._cruise_table[:, reachable]
        self.previous = PreviousPlan() if keep_previous else None
        self.arcs = bool(arcs)
        self.arc_accel = float(arc_accel) if math.isinf(float(arc_accel)) else _positive_finite(
            "arc_accel", arc_accel)
        if self.arcs:  # exact Dubins motions, the same in the robot's frame at every replan (`spline_arcs`)
            self.arc_controls = np.vstack([
                arc_controls(self.robot.v_max, self.robot.omega_max, self.horizon, ARC_BINS),
                arc_controls(self.robot.v_max, self.robot.omega_max, self.horizon, SLOW_ARC_BINS, 0.5)])
        self.guide = GoalGuide(self.robot.radius)
        self.fallback = EvasiveFallback(self.robot, self.brake_decel) if evasive else None

    def goal_waypoints(self, goal_local) -> np.ndarray:
        """`goal_disk.goal_waypoints` for this planner: reach v_max horizon, its goal_tolerance."""
        return goal_waypoints(goal_local, self.robot.v_max * self.horizon, self.goal_tolerance)

    def goal_gap(self, goal_distance) -> np.ndarray:
        """`goal_disk.goal_gap` with this planner's goal_tolerance."""
        return goal_gap(goal_distance, self.goal_tolerance)

    # -- planning ----------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the cached grids and the previous plan."""
        self.collision.clear()
        self.guide.clear()
        if self.previous is not None:
            self.previous.clear()

    def _accepted(self, problem: Problem, times: np.ndarray, attempt: Attempt, plan) -> None:
        """Keep the accepted plan's rollout: its rest is a candidate at the next replan (`spline_memory`)."""
        if self.previous is not None:
            self.previous.remember(plan.times, plan.states)

    def _rejected(self, problem: Problem) -> None:
        """No verified plan: the next replan starts without a previous plan."""
        if self.previous is not None:
            self.previous.clear()

    def _prepare(self, problem: Problem, times: np.ndarray) -> dict:
        field = self.guide.field(problem.goal, problem.obstacles, problem.obstacle_union, problem.state[:2],
                                 self.robot.v_max * self.horizon)
        return {"grids": self.collision.grids(problem, times), "goal_distance": field, "ranked": None,
                "times": times}

    def _attempt_names(self, problem: Problem) -> tuple:
        """The best candidate, then (status fallback) the next best ones, each verified exactly, and the turn
        attempt (`turning.turn_then`: turn toward the goal on the spot, then the best candidate from there),
        which comes first when the goal is behind the robot (more than `TURN_FIRST_BEARING` off the heading:
        every candidate leaves along the heading) and is left out when turn_first is off."""
        names = tuple(f"rank {i}" for i in range(self.n_checked))
        if not self.turn_first:
            return names
        target = self._turn_target(problem)
        if abs(bearing_to(problem.state, target)) > TURN_FIRST_BEARING:
            return ("turn",) + names
        return names + ("turn",)

    def _turn_target(self, problem: Problem) -> np.ndarray:
        """The point to turn toward: the goal, or the farthest visible point of the way around the obstacles
        (computed once per problem)."""
        memo = getattr(self, "_target_of", None)
        if memo is None or memo[0] is not problem:
            memo = (problem, self.guide.carrot(problem.goal, problem.obstacles, problem.obstacle_union,
                                               problem.state[:2], self.robot.v_max * self.horizon))
            self._target_of = memo
        return memo[1]

    def _family(self, waypoints, v_start: float, v_end: float, table):
        """The feasible candidates of one family from the start speed v_start to waypoints (M, 3) reached at v_end
        (m/s), with the tabulated durations `table` (the first of them; the rest computed): (waypoints, durations,
        robot-frame positions (K, N+1, 2)) of the feasible ones."""
        coef, f = self.coefficients(waypoints, v_start)
        ve = np.full(len(f), float(v_end))
        dur = np.concatenate([table, self.durations(tuple(cc[len(table):] for cc in coef), f[len(table):], v_start,
                                                    v_end=ve[len(table):])])
        keep = np.isfinite(dur)
        keep[keep] = self.feasible(tuple(cc[keep] for cc in coef), f[keep], v_start, dur[keep], v_end=ve[keep])
        coef = tuple(cc[keep] for cc in coef)
        return waypoints[keep], dur[keep], self.positions(coef, f[keep], v_start, dur[keep], ve[keep])

    def _rank(self, problem: Problem, ctx: dict) -> dict:
        """Score every candidate; returns the feasible ones ranked by cost (collision-free on the grids first)."""
        grids = ctx["grids"]
        x0, y0, th0, v0 = problem.state
        rel_goal = problem.goal - problem.state[:2]
        c, s = math.cos(th0), math.sin(th0)
        goal_local = np.array([c * rel_goal[0] + s * rel_goal[1], -s * rel_goal[0] + c * rel_goal[1]])
        # durations: the larger of the tabulated ones at the neighbouring start speeds, then verified at v0
        # (the goal candidates are computed directly)
        j = int(np.clip(np.searchsorted(self._speed_bins, v0), 1, len(self._speed_bins) - 1))
        goal_wps = self.goal_waypoints(goal_local)
        families = [self._family(np.vstack([self.waypoints, goal_wps]), v0, 0.0,
                                 np.maximum(self._duration_table[j - 1], self._duration_table[j]))]
        if self.cruise:
            families.append(self._family(self.cruise_waypoints, v0, self.robot.v_max,
                                         np.maximum(self._cruise_table[j - 1], self._cruise_table[j])))
        if self.arcs:
            arcs, heading = arc_positions(self.arc_controls, v0, self.arc_accel, self.dt, self.n_steps)
            families.append((np.column_stack([arcs[:, -1], heading]), np.full(len(arcs), self.horizon), arcs))
        waypoints = np.vstack([fam[0] for fam in families])
        dur = np.concatenate([fam[1] for fam in families])
        local = np.concatenate([fam[2] for fam in families])  # (M, N+1, 2)
        world = np.empty_like(local)
        world[..., 0] = x0 + c * local[..., 0] - s * local[..., 1]
        world[..., 1] = y0 + s * local[..., 0] + c * local[..., 1]
        shifted = self.previous.shifted(problem.state, ctx["times"]) if self.previous is not None else None
        if shifted is not None:  # the rest of the previous plan, last (`spline_memory`)
            world = np.concatenate([world, shifted[None]])
            rel = shifted[-1] - shifted[-2] if np.any(shifted[-1] != shifted[-2]) else np.array([c, s])
            end_heading = math.remainder(math.atan2(rel[1], rel[0]) - th0, 2 * math.pi)
            waypoints = np.vstack([waypoints, [[0.0, 0.0, end_heading]]])
            dur = np.append(dur, self.horizon)
        n_candidates = len(world)
        if n_candidates == 0:
            return {"order": np.zeros(0, int), "n": 0, "n_free": 0}
        d_h = grids.human_distance(world[:, 1:])
        d_o = grids.obstacle_distance(world[:, 1:])
        short_h = grids.human_clearance[None, :] - d_h
        short_o = grids.obstacle_clearance - d_o
        free = np.all(short_h <= 0, axis=1) & np.all(short_o <= 0, axis=1)
        w = self.weights
        goal_dist = self.goal_gap(ctx["goal_distance"](world))
        turn = np.abs(np.angle(np.exp(1j * waypoints[:, 2])))
        cost = (w["goal"] * goal_dist[:, -1] + w["progress"] * goal_dist[:, 1:].mean(axis=1)
                + w["obstacle"] * np.mean(np.maximum(short_o + self.comfort, 0) ** 2, axis=1)
                + w["human"] * np.mean(np.maximum(short_h + self.comfort, 0) ** 2, axis=1)
                + w["turn"] * turn)
        order = np.lexsort((cost, ~free))  # collision-free first, then by cost
        return {"order": order, "free": free, "world": world, "cost": cost, "durations": dur,
                "waypoints": waypoints, "n": n_candidates, "n_free": int(free.sum())}

    def _attempt(self, problem: Problem, times: np.ndarray, name: str, ctx: dict) -> Attempt:
        if name == "turn":
            return turn_then(self.robot, problem, times, self._turn_target(problem), self.brake_decel,
                             lambda sub, sub_times: self._attempt(sub, sub_times, "rank 0",
                                                                  self._prepare(sub, sub_times)))
        if ctx["ranked"] is None:
            ctx["ranked"] = self._rank(problem, ctx)
        ranked = ctx["ranked"]
        diag = {"grid_time": ctx["grids"].build_time, "candidates": ranked["n"],
                "collision_free_candidates": ranked["n_free"]}
        if ranked["n_free"] == 0:
            return Attempt(None, ranked["n"] if name == "rank 0" else 0, f"none of {ranked['n']} feasible candidates is collision-free on the "
                                              f"grids", diag)
        rank = int(name.split()[1])
        if rank >= ranked["n_free"]:
            return Attempt(None, 0, f"only {ranked['n_free']} collision-free candidates", diag)
        k = int(ranked["order"][rank])
        controls, tracking = controls_through(self.robot, problem.state[:3], ranked["world"][k], self.dt)
        diag.update(waypoint=ranked["waypoints"][k], duration=float(ranked["durations"][k]),
                    cost=float(ranked["cost"][k]), tracking_error=tracking, spline_positions=ranked["world"][k])
        msg = (f"candidate {k} of {ranked['n']} feasible ({ranked['n_free']} collision-free on the grids), "
               f"duration {ranked['durations'][k]:.2f} s")
        return Attempt(controls, ranked["n"] if rank == 0 else 0, msg, diag)
