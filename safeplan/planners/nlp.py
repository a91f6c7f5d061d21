"""`NLPPlanner`: receding-horizon trajectory optimisation with CasADi and IPOPT over a B-spline of the flat outputs.

Decision variables: the control points P (n, 2) of a clamped cubic B-spline sigma(t) = (x(t), y(t)) on
[0, T], and one L1 slack per collision row. The first two control points are fixed by the current state
(position; velocity = speed * heading), so the plan starts exactly there. From the derivatives:
speed |sigma'|, heading atan2(y', x'), turn rate (x'y'' - y'x'') / |sigma'|^2.

Constraints (N = T / dt samples, t_k = k dt):
- speed: |Q_i| <= v_max for the derivative control points Q_i, which bounds the speed at every instant
  (convex hull), not just at the samples;
- turn rate, division-free at every sample: |x'y'' - y'x''| <= omega_max (|sigma'|^2 + v_eps^2); at t = 0
  the linear form |heading x sigma''(0)| <= omega_max v0 (which at zero speed says the path leaves along the
  heading);
- heading change between samples at most omega_max dt, also division-free:
  |d_k x sigma'(t_{k+1})| <= tan(omega_max dt) (d_k . sigma'(t_{k+1}) + v_eps^2), d_0 = heading,
  d_k = sigma'(t_k); this also forbids reversing through zero speed, which the turn-rate bound alone allows.
  v_eps (`creep_speed`, default 0.05 v_max): without it both rows of a pair vanish at zero speed, a
  degenerate pair on which IPOPT stalls whenever the robot waits; with 0.02 v_max the rows of the stopped
  samples of a plan that halts (near the goal, or for a person to pass) were still nearly degenerate and
  IPOPT hit its iteration limit there (dual infeasibility up to 1e13). Below v_eps the car may turn faster,
  as it can (on the spot at v = 0), and the executed controls are clipped to omega_max anyway;
- collisions at every sample: sdf_humans_k(sigma(t_k)) + s_k >= clearance_k and
  sdf_obstacles(sigma(t_k)) + s'_k >= clearance', s >= 0, with rho * sum(s) in the cost (an exact L1
  penalty: IPOPT always has a feasible point and returns the least-violating plan). The clearances include
  the margins for the motion between samples (`collision` module docstring).

Distance rows: each sample time gets a grid of the signed distance to the union of the humans' sets at that
time, the static obstacles one grid (`collision.CollisionModel`, `sdf`). The grid values are the
coefficients of a uniform cubic tensor B-spline and are NLP parameters (tens of thousands of numbers), so
nonconvex and multi-part sets cost one row per sample and the NLP is built once; each call only sets
parameters and an initial guess. Three measures keep this fast (measured on the benchmark scenario):
- the 4 x 4 coefficient patch around each sample is gathered by one MX node whose indices are piecewise
  constant in x; the rest of the NLP is one SX function;
- the distance rows' gradients and Hessians are written out by hand (chain rule through the constant map
  from control points to sample positions); CasADi's AD of the same expressions was 2.5 times larger;
- the solver is called through `Function.buffer()` with numpy arrays (no DM conversion of the parameters).
CasADi's own `bspline` node with MX coefficients, tried first, was 20 times slower per iteration: its
derivative sweeps carry the whole coefficient vector.

Cost: mean smoothed distance sqrt(d^2 + epsilon^2) (epsilon = `goal_smoothing`, 5 cm: a smooth bowl at the
target, which keeps the samples of a stopped plan from being pulled hard into the degenerate region above)
of the samples to a target (progress), the smoothed distance at the end of the horizon,
squared acceleration (smoothness), and, when the goal is within reach of the horizon, the squared final
speed (so the robot stops at the goal instead of passing it). The target is the goal, or, when static
obstacles hide it, the farthest visible point of the shortest grid path around them (`geodesic.GoalGuide`).

Warm start: the previous solution shifted by the elapsed time, its tail extended at constant velocity,
refitted to the new start, with the previous multipliers shifted alike and a small initial barrier
parameter. The initial guess never has zero speed (the flat-output map is singular there). Attempts: warm
(at most `warm_max_iter` iterations), then cold from the least-colliding of 15 Dubins-feasible guesses
(straight for the target or around a via point to either side, at three speeds, scored on the grids),
then cold from a crawl along the heading; then the braking plan (`Planner.plan`). The cold attempts see
exactly the inputs a fresh planner would (the cached grids depend only on the query), and IPOPT is
deterministic, so the warm receding horizon never fails where a cold solve succeeds. IPOPT prints nothing;
solver exceptions become failed attempts.

Cost per replan (`NLPPlanner` options; the plans are verified by the exact check whatever they are):
`reuse_solver` shares the built NLP and solvers among the planners of equal settings in a process (a sweep
builds a planner per episode), `lean_ipopt` turns off MUMPS's scaling of the small KKT systems and an unused
CasADi function, `compiled` evaluates the core functions as C compiled once per machine (`nlp_compiled`).

Modules: the NLP's expressions (`nlp_formulation`), the IPOPT solvers and their sharing (`nlp_solver`), the
compiled core (`nlp_compiled`), the initial guesses and warm starts (`nlp_guess`), the attempts (this module).
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..errors import PlannerError
from ..plan import Attempt, Planner, Problem
from ..robot import DubinsCar, _positive_finite
from .bspline import ClampedCubic
from .collision import CollisionModel
from .evasive import EvasiveFallback
from .extension import ExtendsPredictions, check_beyond_prediction
from .geodesic import GoalGuide
from .nlp_formulation import NLPStructure
from .nlp_guess import InitialGuesses
from .nlp_progress import restart_if_stalled
from .nlp_solver import ipopt_options, solvers_for, warm_options
from .tracking import controls_through
from .turning import TURN_FIRST_BEARING, bearing_to, turn_then

_ACCEPTED = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
#: The shortest horizon (s) with the default number of control points, round(horizon / 0.3) + 3 >= 5.
MIN_HORIZON = 0.45


def default_control_points(horizon: float) -> int:
    """The default number of spline control points for a horizon (s): round(horizon / 0.3) + 3."""
    return round(float(horizon) / 0.3) + 3


class NLPPlanner(ExtendsPredictions, InitialGuesses, Planner):
    """Trajectory optimisation over a clamped cubic B-spline of (x, y), solved by IPOPT; see the module docstring.

    Call `plan` (the `Planner` interface). Each call sets parameters and an initial guess of an NLP built once
    in the constructor; the attempts are warm, then cold from the least-colliding of 15 Dubins-feasible
    guesses, then cold from a crawl along the heading (plus the turn-first attempt), and every result passes
    the exact collision check before it is returned.

    Parameters
    ----------
    robot : safeplan.DubinsCar or None, optional
        The robot (limits, radius); None (default) uses `DubinsCar()`.
    horizon : float, optional
        Planning horizon (s), default 3; a multiple (>= 2) of `dt`.
    dt : float, optional
        Sample step (s), default 0.1 (N = horizon / dt samples).
    n_control_points : int or None, optional
        Spline control points, at least 5; None (default) uses round(horizon / 0.3) + 3.
    grid_size : int, optional
        Nodes per side of each sample's distance grid of the people's sets (one grid per sample), an integer
        >= 8; default 41.
    obstacle_grid_size : int, optional
        Nodes per side of the static obstacles' distance grid, an integer >= 8; default 81.
    human_speed : float, optional
        How fast a set may move between samples (m/s), for the between-sample margin; default 0.6, >= 0.
    buffer : float, optional
        Extra clearance (m) asked of the solver beyond the margins; default 0.02, >= 0.
    brake_decel : float, optional
        Deceleration of the braking fallback (m/s^2), positive (inf: stop at once); default 1.
    warm_start : bool, optional
        Reuse the previous solution (default True).
    max_iter : int, optional
        IPOPT iteration limit per cold attempt (default 80).
    warm_max_iter : int, optional
        IPOPT iteration limit per warm attempt (default 40; a warm start that needs more is worse than a
        cold one).
    max_cpu_time : float, optional
        IPOPT CPU-time limit per solve (s), default 10: a guard against hangs only (results must not depend on
        the machine's speed).
    w_progress : float, optional
        Weight of the mean distance of the samples to the target, default 1, >= 0.
    w_terminal : float, optional
        Weight of the distance to the target at the end of the horizon, default 1, >= 0.
    w_accel : float, optional
        Weight of the squared acceleration, default 0.05, >= 0.
    w_stop : float, optional
        Weight of the squared final speed when the goal is within reach of the horizon, default 2, >= 0.
    penalty : float, optional
        rho, the weight of the L1 collision slacks (slacks in m), default 20, >= 0.
    tol : float, optional
        IPOPT's tolerance, default 1e-3 (every returned plan passes the exact check anyway).
    warm_mu : float, optional
        IPOPT's initial barrier parameter on warm starts, default 1e-5.
    ipopt_options : dict or None, optional
        Extra IPOPT options for all solves (names with or without the "ipopt." prefix).
    warm_ipopt_options : dict or None, optional
        Extra IPOPT options for the warm solves only.
    turn_first : bool, optional
        Add the attempt that turns toward the target first (`turning.turn_then`; the first attempt when the
        target is behind the robot); default True.
    evasive : bool, optional
        When no attempt gives a verified plan, return the evasive plan (`evasive.EvasiveFallback`, status
        `evasive`) instead of braking; default True.
    beyond_prediction : str, optional
        "extend" (default) or "hold": what the plan is checked against after a prediction that ends before the
        horizon (`extension.ExtendsPredictions`, which documents it).
    extend_by : float, optional
        How far (s) "extend" carries a prediction on; default 0.5 (`extension.ExtendsPredictions`).
    creep_speed : float or None, optional
        v_eps (m/s), the speed below which the turn-rate and heading rows are relaxed (module docstring),
        positive; None (default) uses 0.05 v_max.
    goal_smoothing : float, optional
        epsilon (m) of the smoothed distance sqrt(d^2 + epsilon^2) in the progress cost, positive; default 0.05.
    warm_slack : float, optional
        The warm attempt keeps the warm barrier and multipliers only while the shifted previous plan misses the
        new sets' clearances by at most this much in total (m, summed over the samples; default 0.1, >= 0, inf:
        always); otherwise it starts from the same guess with the cold solver's settings.
    reuse_solver : bool, optional
        Share the built NLP and its IPOPT solvers with the other planners of equal settings in this process and
        thread (`nlp_solver.solvers_for`; built once instead of once per planner); default True. Plans are the
        same either way (a solve depends only on its inputs).
    lean_ipopt : bool, optional
        Default True: MUMPS does not scale the KKT matrix (IPOPT's `mumps_scaling` and
        `mumps_permuting_scaling` 0: cheaper iterations on this small, well-scaled NLP) and CasADi does not build
        the unused gradient of the Lagrangian (`nlp_solver.ipopt_options`); False: IPOPT's and CasADi's
        defaults. An `ipopt_options` entry overrides either IPOPT setting.
    restart_stalled : bool, optional
        When a verified warm plan gains less than `stall_fraction` of min(v_max horizon, the distance to the
        target) toward the target, solve the cold attempt too and take its plan when it is verified and gains
        more (`nlp_progress`: the warm start otherwise keeps detouring around where people were); default True.
    stall_fraction : float, optional
        The fraction above, in [0, 1]; default 0.25.
    compiled : bool, optional
        Evaluate the NLP's core functions (cost, rows, Jacobian, Hessian) as C compiled with the system's C
        compiler, cached on disk in `<cache>/nlp/` (`nlp_compiled`): the first planner of a structure on a
        machine compiles it (about a minute for the default horizon), later ones load it; the function
        evaluations are then about 1.6 times as fast. When compiling fails the SX functions are used and `compiled_status` says why; the
        plans are the same either way. Default False.

    Raises
    ------
    PlannerError
        Naming the offending value, for a non-positive or non-finite horizon, dt, max_cpu_time, tol or warm_mu,
        a horizon that is not a multiple of dt, fewer than 5 control points, a grid size below 8, or a negative
        speed, buffer, weight or deceleration.
    """

    name = "nlp"

    def __init__(self, robot: DubinsCar | None = None, horizon: float = 3.0, dt: float = 0.1,
                 n_control_points: int | None = None, grid_size: int = 41, obstacle_grid_size: int = 81,
                 human_speed: float = 0.6, buffer: float = 0.02, brake_decel: float = 1.0,
                 warm_start: bool = True, max_iter: int = 80, warm_max_iter: int = 40, max_cpu_time: float = 10.0,
                 w_progress: float = 1.0, w_terminal: float = 1.0, w_accel: float = 0.05,
                 w_stop: float = 2.0, penalty: float = 20.0, tol: float = 1e-3, warm_mu: float = 1e-5,
                 ipopt_options: dict | None = None, warm_ipopt_options: dict | None = None,
                 turn_first: bool = True, evasive: bool = True, creep_speed: float | None = None,
                 goal_smoothing: float = 0.05, warm_slack: float = 0.1, reuse_solver: bool = True,
                 lean_ipopt: bool = True, compiled: bool = False, beyond_prediction: str = "extend",
                 extend_by: float = 0.5, restart_stalled: bool = True, stall_fraction: float = 0.25):
        self._set_robot_and_horizon(robot, horizon, dt)
        self.restart_stalled = bool(restart_stalled)
        self.stall_fraction = _positive_finite("stall_fraction", stall_fraction, allow_zero=True)
        if self.stall_fraction > 1:
            raise PlannerError(f"stall_fraction must lie in [0, 1], got {stall_fraction!r}")
        self.beyond_prediction, self.extend_by = check_beyond_prediction(beyond_prediction, extend_by)
        self.turn_first = bool(turn_first)
        if n_control_points is None:
            n_cp = default_control_points(self.horizon)
            if n_cp < 5:
                raise PlannerError(f"horizon ({horizon} s) is too short for the default round(horizon / 0.3) + 3 = "
                                   f"{n_cp} control points (at least 5): give a horizon of at least "
                                   f"{MIN_HORIZON} s, or n_control_points")
        else:
            n_cp = int(n_control_points)
        if n_cp < 5:
            raise PlannerError(f"n_control_points must be at least 5, got {n_control_points!r}")
        self.n_control_points = n_cp
        for name, value in (("grid_size", grid_size), ("obstacle_grid_size", obstacle_grid_size)):
            if int(value) != value or value < 8:
                raise PlannerError(f"{name} must be an integer >= 8, got {value!r}")
        self.grid_size = int(grid_size)
        self.obstacle_grid_size = int(obstacle_grid_size)
        self.human_speed = _positive_finite("human_speed", human_speed, allow_zero=True)
        self.buffer = _positive_finite("buffer", buffer, allow_zero=True)
        self.brake_decel = float(brake_decel) if math.isinf(float(brake_decel)) else _positive_finite(
            "brake_decel", brake_decel)
        self.warm_start = bool(warm_start)
        self.max_iter = int(max_iter)
        self.warm_max_iter = int(warm_max_iter)
        # v_eps of the turn-rate and heading rows (m/s), module docstring
        self.creep_speed = (0.05 * self.robot.v_max if creep_speed is None
                            else _positive_finite("creep_speed", creep_speed))
        self.goal_smoothing = _positive_finite("goal_smoothing", goal_smoothing)
        self.warm_slack = float(warm_slack) if math.isinf(float(warm_slack)) else _positive_finite(
            "warm_slack", warm_slack, allow_zero=True)
        self.reuse_solver = bool(reuse_solver)
        self.lean_ipopt = bool(lean_ipopt)
        self.compiled = bool(compiled)
        self.max_cpu_time = _positive_finite("max_cpu_time", max_cpu_time)
        self.tol = _positive_finite("tol", tol)
        self.warm_mu = _positive_finite("warm_mu", warm_mu)
        self.ipopt_options = {f"ipopt.{k}" if not k.startswith("ipopt.") else k: v
                              for k, v in dict(ipopt_options or {}).items()}
        self.warm_ipopt_options = {f"ipopt.{k}" if not k.startswith("ipopt.") else k: v
                                   for k, v in dict(warm_ipopt_options or {}).items()}
        self.weights = {"progress": w_progress, "terminal": w_terminal, "accel": w_accel, "stop": w_stop,
                        "penalty": penalty}
        for k, v in self.weights.items():
            _positive_finite(f"w_{k}" if k != "penalty" else "penalty", v, allow_zero=True)
        self.basis = ClampedCubic(n_cp, self.horizon)
        self.sample_times = self.dt * np.arange(self.n_steps + 1)
        self._b0 = self.basis.basis(self.sample_times, 0)
        self._b1 = self.basis.basis(self.sample_times, 1)
        self._b2 = self.basis.basis(self.sample_times, 2)
        self._deriv = self.basis.derivative_points()
        self.guide = GoalGuide(self.robot.radius)
        self.collision = CollisionModel(self.robot, self.horizon, self.dt, self.grid_size, self.obstacle_grid_size,
                                        self.human_speed, self.buffer)
        self._warm: dict | None = None
        self.fallback = EvasiveFallback(self.robot, self.brake_decel) if evasive else None
        self._build()

    # -- the NLP, built once -------------------------------------------------------------------------------
    def _build(self):
        """Build (or, with `reuse_solver`, fetch the shared) NLP and its cold and warm IPOPT solvers
        (`nlp_formulation.formulate`, `nlp_solver.solvers_for`)."""
        structure = NLPStructure(b0=self._b0, b1=self._b1, b2=self._b2, deriv=self._deriv, n_steps=self.n_steps,
                                 dt=self.dt, grid_size=self.grid_size, obstacle_grid_size=self.obstacle_grid_size,
                                 v_max=self.robot.v_max, omega_max=self.robot.omega_max,
                                 creep_speed=self.creep_speed, goal_smoothing=self.goal_smoothing,
                                 weights=tuple(sorted((k, float(v)) for k, v in self.weights.items())))
        cold = ipopt_options(self.max_iter, self.max_cpu_time, self.tol, self.lean_ipopt, self.ipopt_options)
        warm = warm_options(cold, self.warm_mu, self.warm_max_iter, self.warm_ipopt_options)
        formulation, self._solvers = solvers_for(structure, cold, warm, shared=self.reuse_solver,
                                                 compiled=self.compiled)
        self._formulation = formulation
        #: whether the NLP's core functions run as compiled C, and if not why (`nlp_compiled.compile_core`)
        self.compiled_status = formulation.compiled_status
        self._layout = formulation.layout
        self._rows = formulation.rows
        self._lbg, self._ubg = formulation.lbg, formulation.ubg
        self._coef_sizes = formulation.coefficient_sizes
        self._n_x = formulation.n_x
        self._n_free = formulation.n_free

    # -- per call ------------------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the warm start and the cached grids: the next call is a cold start."""
        self._warm = None
        self.collision.clear()
        self.guide.clear()

    def _prepare(self, problem: Problem, times: np.ndarray) -> dict:
        grids = self.collision.grids(problem, times)
        humans, obstacles = grids.humans, grids.obstacles
        margin_h, margin_o = grids.human_clearance, grids.obstacle_clearance
        x0 = problem.state[:2]
        th, v0 = problem.state[2], problem.state[3]
        hd = np.array([math.cos(th), math.sin(th)])
        knot = self.basis.knots[4] - self.basis.knots[3]
        p1 = x0 + knot / 3 * v0 * hd
        # aim at the goal, or, when static obstacles hide it, at the farthest point of the shortest path around
        # them that the robot can see within its reach (the NLP is local; this keeps it out of dead ends)
        reach = self.robot.v_max * self.horizon
        target = self.guide.carrot(problem.goal, problem.obstacles, problem.obstacle_union, x0, reach)
        self._target_of = (problem, target)
        at_goal = bool(np.allclose(target, problem.goal))
        goal_in_reach = at_goal and np.linalg.norm(problem.goal - x0) <= reach
        small = self._layout.pack({
            "x0": x0, "p1": p1, "hd": hd, "goal": target, "stop": float(goal_in_reach),
            "margin_h": margin_h, "margin_o": margin_o,
            "h_org": humans.origins.T, "h_inv": 1.0 / humans.spacing,
            "o_org": obstacles.origins[0], "o_inv": 1.0 / obstacles.spacing[0],
        })
        params = np.concatenate([small, np.transpose(humans.values, (0, 2, 1)).ravel(),
                                 obstacles.values[0].ravel(order="F")])
        lbg, ubg = self._lbg.copy(), self._ubg.copy()
        lbg[self._rows["turn0"]] = -self.robot.omega_max * v0
        ubg[self._rows["turn0"]] = self.robot.omega_max * v0
        return {"params": params, "lbg": lbg, "ubg": ubg, "humans": humans, "obstacles": obstacles,
                "margin_h": margin_h, "margin_o": margin_o, "p0": x0, "p1": p1, "hd": hd, "target": target,
                "grid_time": grids.build_time}

    def _attempt_names(self, problem: Problem) -> tuple:
        """warm (when usable), cold, cold_slow, and turn (`turning.turn_then`); turn comes first when the target
        is behind the robot (more than `TURN_FIRST_BEARING` off the heading), where the spline, which leaves
        along the heading, cannot converge, and is left out when turn_first is off."""
        names = ("warm", "cold", "cold_slow") if self.warm_start and self._warm_usable(problem) else ("cold",
                                                                                                    "cold_slow")
        if not self.turn_first:
            return names
        memo = getattr(self, "_target_of", None)  # the target `_prepare` found for this very problem
        if memo is not None and memo[0] is problem:
            target = memo[1]
        else:
            target = self.guide.carrot(problem.goal, problem.obstacles, problem.obstacle_union, problem.state[:2],
                                       self.robot.v_max * self.horizon)
        if abs(bearing_to(problem.state, target)) > TURN_FIRST_BEARING:
            return ("turn",) + names
        return names + ("turn",)

    def _warm_usable(self, problem: Problem) -> bool:
        if self._warm is None:
            return False
        shift = problem.t0 - self._warm["t0"]
        if not (0.0 <= shift < self.horizon):
            return False
        predicted = self.basis.basis([shift]) @ self._warm["points"]
        return float(np.linalg.norm(predicted[0] - problem.state[:2])) < 0.5

    def _attempt(self, problem: Problem, times: np.ndarray, name: str, ctx: dict) -> Attempt:
        if name == "warm" and self.restart_stalled:
            return restart_if_stalled(self, problem, times, ctx["target"], self._solve(problem, times, name, ctx),
                                      lambda: self._solve(problem, times, "cold", ctx))
        return self._solve(problem, times, name, ctx)

    def _solve(self, problem: Problem, times: np.ndarray, name: str, ctx: dict) -> Attempt:
        """One attempt: `name` is warm, cold, cold_slow (IPOPT from that attempt's guess) or turn."""
        if name == "turn":
            return turn_then(self.robot, problem, times, ctx["target"], self.brake_decel,
                             lambda sub, sub_times: self._attempt(sub, sub_times, "cold",
                                                                  self._prepare(sub, sub_times)))
        started = time.perf_counter()
        guess_pos = self._guess_positions(problem, name, ctx["target"], ctx)
        points = self.basis.fit(self.sample_times, guess_pos, fixed_first=2, fixed=np.vstack([ctx["p0"], ctx["p1"]]))
        points = self._limit_speed(points, 0.98 * self.robot.v_max)
        pos = self._b0 @ points
        # slacks that make the collision rows hold at the start (the numpy twin of the rows' spline)
        d_h = ctx["humans"].lookup_cubic(pos[1:])
        d_o = ctx["obstacles"].lookup_cubic(pos[1:, None, :])[:, 0]
        slack0 = np.concatenate([np.maximum(0.0, ctx["margin_h"] - d_h), np.maximum(0.0, ctx["margin_o"] - d_o)])
        x_init = np.concatenate([points[2:].ravel(order="F"), slack0])
        # a warm start is near the new optimum only if the shifted plan still clears the new sets; one that now
        # collides (a set appeared or grew) is solved from the same guess with the cold barrier and no multipliers:
        # from far off, the warm start's tiny barrier parameter makes IPOPT creep
        warm = name == "warm" and float(slack0.sum()) <= self.warm_slack
        solver = self._solvers["warm" if warm else "cold"]
        args = {"x0": x_init, "p": ctx["params"], "lbg": ctx["lbg"], "ubg": ctx["ubg"],
                "lbx": np.concatenate([np.full(self._n_free, -np.inf), np.zeros(2 * self.n_steps)]),
                "ubx": np.full(self._n_x, np.inf)}
        if warm:
            args["lam_g0"], args["lam_x0"] = self._shifted_duals(problem.t0 - self._warm["t0"])
        sol, stats = solver.solve(**args)
        status = str(stats.get("return_status", "unknown"))
        iters = int(stats.get("iter_count", 0))
        if not 0 <= iters <= max(self.max_iter, self.warm_max_iter):  # not set when IPOPT refused to start
            iters = 0
        diag = {"ipopt_status": status, "solver_time": time.perf_counter() - started,
                "grid_time": ctx["grid_time"], "human_cell": float(np.max(ctx["humans"].spacing)),
                "obstacle_cell": float(ctx["obstacles"].spacing[0])}
        xs = np.asarray(sol["x"]).ravel()
        if not np.all(np.isfinite(xs)):
            return Attempt(None, iters, f"IPOPT returned non-finite values ({status})", diag)
        if status not in _ACCEPTED:
            return Attempt(None, iters, f"IPOPT did not converge ({status}, {iters} iterations)", diag)
        free = xs[:self._n_free].reshape(self.n_control_points - 2, 2, order="F")
        points = np.vstack([ctx["p0"], ctx["p1"], free])
        slack = xs[self._n_free:]
        pos = self._b0 @ points
        controls, tracking = controls_through(self.robot, problem.state[:3], pos, self.dt)
        diag.update(control_points=points, knots=self.basis.knots, lam_g=np.asarray(sol["lam_g"]).ravel(),
                    lam_x=np.asarray(sol["lam_x"]).ravel(), max_slack=float(slack.max(initial=0.0)),
                    tracking_error=tracking, spline_positions=pos)
        msg = f"IPOPT {status} in {iters} iterations ({name} start)"
        if slack.max(initial=0.0) > 1e-6:
            msg += f"; collision rows violated by up to {slack.max():.3f} m in the grid model"
        return Attempt(controls, iters, msg, diag)

    def _accepted(self, problem: Problem, times, attempt: Attempt, plan) -> None:
        d = attempt.diagnostics
        if "control_points" not in d:  # a turn that took the whole horizon: nothing to shift
            self._warm = None
            return
        # after a turn, the solution belongs to the sub-problem that starts when the turn ends
        self._warm = {"t0": d.get("turn_t0", problem.t0), "points": d["control_points"], "lam_g": d["lam_g"],
                      "lam_x": d["lam_x"]}

    def _rejected(self, problem: Problem) -> None:
        self._warm = None
