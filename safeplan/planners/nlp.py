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
"""
from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from ..errors import PlannerError
from ..plan import Attempt, Planner, Problem
from ..robot import DubinsCar, _positive_finite
from .bspline import ClampedCubic
from .collision import CollisionModel
from .evasive import EvasiveFallback
from .geodesic import GoalGuide
from .tracking import controls_through
from .turning import TURN_FIRST_BEARING, bearing_to, turn_then

_ACCEPTED = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
#: The shortest horizon (s) with the default number of control points, round(horizon / 0.3) + 3 >= 5.
MIN_HORIZON = 0.45


def default_control_points(horizon: float) -> int:
    """The default number of spline control points for a horizon (s): round(horizon / 0.3) + 3."""
    return round(float(horizon) / 0.3) + 3


class _Layout:
    """Named blocks of one flat MX parameter vector."""

    def __init__(self):
        self.sizes: dict[str, tuple] = {}
        self.total = 0

    def add(self, name: str, size: int):
        self.sizes[name] = (self.total, size)
        self.total += size

    def split(self, sym):
        return {k: sym[s:s + n] for k, (s, n) in self.sizes.items()}

    def pack(self, values: dict) -> np.ndarray:
        out = np.zeros(self.total)
        for k, (s, n) in self.sizes.items():
            out[s:s + n] = np.asarray(values[k], dtype=float).ravel(order="F")
        return out


def _cross(a, b):
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def _dot(a, b):
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]


def _cubic_weights(f):
    """Uniform cubic B-spline weights (4 rows) at fractional positions f in [0, 1) within a cell."""
    return [(1 - f) ** 3 / 6, (3 * f ** 3 - 6 * f ** 2 + 4) / 6, (-3 * f ** 3 + 3 * f ** 2 + 3 * f + 1) / 6,
            f ** 3 / 6]


def _grid_cells(u, size: int):
    """Node coordinates u (2, M) clamped to [1, size - 2) and their cells floor(u) (2, M)."""
    u = ca.fmin(ca.fmax(u, 1.0), size - 2.0 - 1e-9)
    return u, ca.floor(u)


def _cubic_weight_derivatives(f):
    """First and second derivatives (4 rows each) of `_cubic_weights` with respect to f."""
    first = [-(1 - f) ** 2 / 2, (9 * f ** 2 - 12 * f) / 6, (-9 * f ** 2 + 6 * f + 3) / 6, f ** 2 / 2]
    second = [1 - f, 3 * f - 2, 1 - 3 * f, f]
    return first, second


def _grid_spline(u_raw, size: int, patch):
    """Tensor cubic B-spline at node coordinates u_raw (2, M) from each point's 4 x 4 coefficient patch (16, M).

    Row a + 4 b of the patch holds coefficient (cell_x - 1 + a, cell_y - 1 + b); coefficient (i, j) is centred
    at node (i, j), so the spline of grid samples reproduces linear functions exactly. Returns the value
    (1, M), its gradient (2, M) and Hessian entries (xx, xy, yy) (3, M) with respect to u_raw, written out
    by hand: CasADi's AD of this expression would be several times larger. Outside [1, size - 2] the point
    is clamped onto the domain and the derivative across that side is zero.
    """
    lo, hi = 1.0, size - 2.0 - 1e-9
    u = ca.fmin(ca.fmax(u_raw, lo), hi)
    inside = (u_raw >= lo) * (u_raw <= hi)
    cell = ca.floor(u)
    f = u - cell
    wx, wy = _cubic_weights(f[0, :]), _cubic_weights(f[1, :])
    (dwx, ddwx), (dwy, ddwy) = _cubic_weight_derivatives(f[0, :]), _cubic_weight_derivatives(f[1, :])
    col = [sum(wy[b] * patch[a + 4 * b, :] for b in range(4)) for a in range(4)]
    col1 = [sum(dwy[b] * patch[a + 4 * b, :] for b in range(4)) for a in range(4)]
    col2 = [sum(ddwy[b] * patch[a + 4 * b, :] for b in range(4)) for a in range(4)]
    value = sum(wx[a] * col[a] for a in range(4))
    gx = sum(dwx[a] * col[a] for a in range(4)) * inside[0, :]
    gy = sum(wx[a] * col1[a] for a in range(4)) * inside[1, :]
    hxx = sum(ddwx[a] * col[a] for a in range(4)) * inside[0, :]
    hxy = sum(dwx[a] * col1[a] for a in range(4)) * inside[0, :] * inside[1, :]
    hyy = sum(wx[a] * col2[a] for a in range(4)) * inside[1, :]
    return value, ca.vertcat(gx, gy), ca.vertcat(hxx, hxy, hyy)


def _patch_index(cell, size: int, offsets):
    """Flat indices (16, M) of the 4 x 4 coefficient patches around cells (2, M) of column-major grids of
    `size` x `size` coefficients, grid m starting at offsets[m]; row a + 4 b is coefficient
    (cell_x - 1 + a, cell_y - 1 + b)."""
    base = cell[0, :] - 1 + size * (cell[1, :] - 1) + ca.DM(np.asarray(offsets, dtype=float)).T
    return ca.vertcat(*[base + a + size * b for b in range(4) for a in range(4)])


class _BufferedSolver:
    """An nlpsol called through `Function.buffer()`: inputs and outputs are numpy arrays shared with CasADi
    (no conversion; converting the tens of thousands of grid values to a DM costs milliseconds per call)."""

    def __init__(self, solver: ca.Function):
        self.solver = solver
        self.inputs = {n: np.zeros(solver.numel_in(i)) for i, n in enumerate(solver.name_in())}
        self.outputs = {n: np.zeros(solver.numel_out(i)) for i, n in enumerate(solver.name_out())}
        self._buffer, self._trigger = solver.buffer()
        for i, n in enumerate(solver.name_in()):
            self._buffer.set_arg(i, memoryview(self.inputs[n]))
        for i, n in enumerate(solver.name_out()):
            self._buffer.set_res(i, memoryview(self.outputs[n]))

    def solve(self, **args) -> tuple[dict, dict]:
        """Solve with the given inputs (missing multipliers are zero); returns copies of the outputs and the stats."""
        for n, arr in self.inputs.items():
            if n in args:
                arr[:] = np.asarray(args[n], dtype=float).ravel()
            elif n.startswith("lam"):
                arr[:] = 0.0
        self._trigger()
        return {n: v.copy() for n, v in self.outputs.items()}, dict(self._buffer.stats())


class NLPPlanner(Planner):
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
    creep_speed : float or None, optional
        v_eps (m/s), the speed below which the turn-rate and heading rows are relaxed (module docstring),
        positive; None (default) uses 0.05 v_max.
    goal_smoothing : float, optional
        epsilon (m) of the smoothed distance sqrt(d^2 + epsilon^2) in the progress cost, positive; default 0.05.
    warm_slack : float, optional
        The warm attempt keeps the warm barrier and multipliers only while the shifted previous plan misses the
        new sets' clearances by at most this much in total (m, summed over the samples; default 0.1, >= 0, inf:
        always); otherwise it starts from the same guess with the cold solver's settings.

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
                 goal_smoothing: float = 0.05, warm_slack: float = 0.1):
        self._set_robot_and_horizon(robot, horizon, dt)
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
        self.max_cpu_time = _positive_finite("max_cpu_time", max_cpu_time)
        self.tol = _positive_finite("tol", tol)
        self.warm_mu = _positive_finite("warm_mu", warm_mu)
        self.ipopt_options = {f"ipopt.{k}" if not k.startswith("ipopt.") else k: v
                              for k, v in dict(ipopt_options or {}).items()}
        self.warm_ipopt_options = {f"ipopt.{k}" if not k.startswith("ipopt.") else k: v
                                   for k, v in dict(warm_ipopt_options or {}).items()}
        self.weights = dict(progress=w_progress, terminal=w_terminal, accel=w_accel, stop=w_stop, penalty=penalty)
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
        """Build the NLP once: an SX core (cost, rows) fed by an MX gather of the distance-grid patches.

        The grid coefficients (tens of thousands of numbers) are NLP parameters, but only the 16 coefficients
        around each sample enter the SX core, so IPOPT's exact Hessian stays as cheap as without them.
        """
        n, N, G, Gs = self.n_control_points, self.n_steps, self.grid_size, self.obstacle_grid_size
        r, w = self.robot, self.weights
        lay = _Layout()
        for name, size in (("x0", 2), ("p1", 2), ("hd", 2), ("goal", 2), ("stop", 1), ("margin_h", N),
                           ("margin_o", 1), ("h_org", 2 * N), ("h_inv", N), ("o_org", 2), ("o_inv", 1)):
            lay.add(name, size)
        self._layout = lay
        self._coef_sizes = (G * G * N, Gs * Gs)
        n_free = 2 * (n - 2)
        n_x = n_free + 2 * N

        xs = ca.SX.sym("x", n_x)
        ps = ca.SX.sym("p", lay.total)
        par = lay.split(ps)
        free = ca.reshape(xs[:n_free], n - 2, 2)
        s_h = xs[n_free:n_free + N]
        s_o = xs[n_free + N:]
        pts = ca.vertcat(ca.reshape(par["x0"], 1, 2), ca.reshape(par["p1"], 1, 2), free)
        pos = ca.sparsify(ca.DM(self._b0)) @ pts
        vel = ca.sparsify(ca.DM(self._b1)) @ pts
        acc = ca.sparsify(ca.DM(self._b2)) @ pts
        qd = ca.sparsify(ca.DM(self._deriv)) @ pts
        hd = ca.reshape(par["hd"], 1, 2)
        sample_pos = pos[1:, :].T  # (2, N)
        u_h = (sample_pos - ca.reshape(par["h_org"], 2, N)) * ca.repmat(ca.reshape(par["h_inv"], 1, N), 2, 1)
        u_o = (sample_pos - ca.repmat(par["o_org"], 1, N)) * par["o_inv"]
        # flat indices (into the whole parameter vector) of each sample's 4 x 4 coefficient patch, both grids
        idx_h = _patch_index(_grid_cells(u_h, G)[1], G, lay.total + (G * G) * np.arange(N))
        idx_o = _patch_index(_grid_cells(u_o, Gs)[1], Gs, np.full(N, lay.total + G * G * N))
        patch_index = ca.Function("patch_index", [xs, ps], [ca.vertcat(ca.vec(idx_h), ca.vec(idx_o))])

        patch_h = ca.SX.sym("patch_h", 16, N)
        patch_o = ca.SX.sym("patch_o", 16, N)
        d_h, grad_h, hess_h = _grid_spline(u_h, G, patch_h)
        d_o, grad_o, hess_o = _grid_spline(u_o, Gs, patch_o)
        d_h, d_o = d_h.T, d_o.T
        # chain rule to positions (metres): u = (pos - origin) * inv
        inv_h = ca.reshape(par["h_inv"], 1, N)
        grad_h = grad_h * ca.repmat(inv_h, 2, 1)
        hess_h = hess_h * ca.repmat(inv_h ** 2, 3, 1)
        grad_o = grad_o * par["o_inv"]
        hess_o = hess_o * par["o_inv"] ** 2
        v2 = ca.sum2(vel ** 2)
        tan_turn = math.tan(min(r.omega_max * self.dt, 1.4))
        # both rows of a pair vanish with the speed (degenerate constraints: IPOPT's multipliers blow up when the
        # robot waits); below a creep speed v_eps they are relaxed by omega v_eps^2 (tan v_eps^2), which the car
        # can honour anyway: at zero speed it may turn on the spot
        v_eps2 = self.creep_speed ** 2
        prev_dir = ca.vertcat(hd, vel[1:N, :])
        nxt = vel[1:, :]
        rows = {
            "speed": (ca.sum2(qd[1:, :] ** 2), -ca.inf, r.v_max ** 2),
            "turn0": (_cross(hd, acc[0:1, :]), None, None),  # bounds +-omega_max v0 at solve time
            "turn_pos": (r.omega_max * (v2[1:] + v_eps2) - _cross(vel[1:, :], acc[1:, :]), 0, ca.inf),
            "turn_neg": (r.omega_max * (v2[1:] + v_eps2) + _cross(vel[1:, :], acc[1:, :]), 0, ca.inf),
            "head_pos": (tan_turn * (_dot(prev_dir, nxt) + v_eps2) - _cross(prev_dir, nxt), 0, ca.inf),
            "head_neg": (tan_turn * (_dot(prev_dir, nxt) + v_eps2) + _cross(prev_dir, nxt), 0, ca.inf),
            "human": (d_h + s_h - par["margin_h"], 0, ca.inf),
            "obstacle": (d_o + s_o - par["margin_o"], 0, ca.inf),
        }
        g_parts, lbg, ubg, self._rows = [], [], [], {}
        start = 0
        for name, (expr, lo, hi) in rows.items():
            size = expr.shape[0]
            self._rows[name] = slice(start, start + size)
            start += size
            g_parts.append(expr)
            lbg.append(np.full(size, -np.inf if lo is None else float(lo)))
            ubg.append(np.full(size, np.inf if hi is None else float(hi)))
        self._lbg = np.concatenate(lbg)
        self._ubg = np.concatenate(ubg)
        goal = ca.repmat(ca.reshape(par["goal"], 1, 2), N, 1)
        dist = ca.sqrt(ca.sum2((pos[1:, :] - goal) ** 2) + self.goal_smoothing ** 2)
        cost = (w["progress"] * ca.sum1(dist) / N + w["terminal"] * dist[N - 1]
                + w["accel"] * self.dt * ca.sum1(ca.sum2(acc ** 2))
                + w["stop"] * par["stop"] * ca.sum2(vel[N, :] ** 2)
                + w["penalty"] * (ca.sum1(s_h) + ca.sum1(s_o)))
        g_all = ca.vertcat(*g_parts)
        # Derivatives. The distance rows are written out by hand (value, gradient and Hessian of the grid
        # spline, chained through the constant map from control points to sample positions); every other
        # row and the cost are polynomial or cheap, and CasADi differentiates them symbolically in SX.
        n_sdf = 2 * N
        g_other = g_all[:-n_sdf]
        lam_f = ca.SX.sym("lam_f")
        lam_g = ca.SX.sym("lam_g", g_all.shape[0])
        b0f = ca.sparsify(ca.DM(self._b0[1:, 2:]))  # sample positions 1..N from the free control points
        eye, zero = ca.SX.eye(N), ca.SX(N, N)
        jac_h = ca.horzcat(ca.diag(grad_h[0, :].T) @ b0f, ca.diag(grad_h[1, :].T) @ b0f, eye, zero)
        jac_o = ca.horzcat(ca.diag(grad_o[0, :].T) @ b0f, ca.diag(grad_o[1, :].T) @ b0f, zero, eye)
        jac = ca.vertcat(ca.jacobian(g_other, xs), jac_h, jac_o)
        lam_h, lam_o = lam_g[-n_sdf:-N], lam_g[-N:]
        weighted = [lam_h * hess_h[i, :].T + lam_o * hess_o[i, :].T for i in range(3)]
        blocks = [b0f.T @ ca.diag(wgt) @ b0f for wgt in weighted]  # xx, xy, yy over the free points
        n_p = n - 2
        h_sdf = ca.blockcat([[blocks[0], blocks[1], ca.SX(n_p, 2 * N)],
                             [blocks[1].T, blocks[2], ca.SX(n_p, 2 * N)],
                             [ca.SX(2 * N, n_p), ca.SX(2 * N, n_p), ca.SX(2 * N, 2 * N)]])
        hess = ca.triu(ca.hessian(lam_f * cost + ca.dot(lam_g[:-n_sdf], g_other), xs)[0]) + ca.triu(h_sdf)
        core_in = [xs, ps, patch_h, patch_o]
        core_fg = ca.Function("core_fg", core_in, [cost, g_all])
        core_grad = ca.Function("core_grad", core_in, [cost, ca.gradient(cost, xs)])
        core_jac = ca.Function("core_jac", core_in, [g_all, jac])
        core_hess = ca.Function("core_hess", core_in + [lam_f, lam_g], [hess])

        # one flat parameter vector [small parameters, human grids, obstacle grid]; the patches are gathered
        # straight from it (no slicing of the large blocks, which would copy them at every evaluation)
        x = ca.MX.sym("x", n_x)
        p = ca.MX.sym("p", lay.total + G * G * N + Gs * Gs)
        p_small = p[:lay.total]
        mlam_f = ca.MX.sym("lam_f")
        mlam_g = ca.MX.sym("lam_g", g_all.shape[0])
        flat = p[patch_index(x, p_small)]  # one gather node; the indices are piecewise constant in x
        patches = [ca.reshape(flat[:16 * N], 16, N), ca.reshape(flat[16 * N:], 16, N)]
        f, g = core_fg(x, p_small, *patches)
        f_, grad = core_grad(x, p_small, *patches)
        g_, jac = core_jac(x, p_small, *patches)
        hess_mx = core_hess(x, p_small, *patches, mlam_f, mlam_g)
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.max_iter": self.max_iter, "ipopt.max_cpu_time": self.max_cpu_time,
                "ipopt.tol": self.tol, "ipopt.acceptable_tol": 10 * self.tol, "ipopt.acceptable_iter": 3,
                "error_on_fail": False,
                "grad_f": ca.Function("grad_f", [x, p], [f_, grad], ["x", "p"], ["f", "grad_f_x"]),
                "jac_g": ca.Function("jac_g", [x, p], [g_, jac], ["x", "p"], ["g", "jac_g_x"]),
                "hess_lag": ca.Function("hess_lag", [x, p, mlam_f, mlam_g], [hess_mx],
                                        ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])}
        opts.update(self.ipopt_options)
        problem = {"x": x, "p": p, "f": f, "g": g}
        opts["calc_lam_p"] = False  # the sensitivity to the (large) parameter vector is never needed
        self._solvers = {
            "cold": _BufferedSolver(ca.nlpsol("safeplan_nlp_cold", "ipopt", problem, opts)),
            # a warm start also restarts the barrier near the previous solution: small mu, primal and dual
            # iterates kept close to where they are
            "warm": _BufferedSolver(ca.nlpsol("safeplan_nlp_warm", "ipopt", problem, {
                **opts, "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": self.warm_mu,
                "ipopt.warm_start_bound_push": 1e-6, "ipopt.warm_start_slack_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.warm_start_bound_frac": 1e-6,
                "ipopt.warm_start_slack_bound_frac": 1e-6, "ipopt.max_iter": self.warm_max_iter,
                **self.warm_ipopt_options})),
        }
        self._n_x = n_x
        self._n_free = n_free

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

    def _guess_positions(self, problem: Problem, name: str, target, ctx) -> np.ndarray:
        """Initial-guess sample positions (N+1, 2) for attempt `name`; never at zero speed."""
        ts = self.sample_times
        x0, th = problem.state[:2], problem.state[2]
        v_min = 0.1 * self.robot.v_max
        if name == "warm":
            shift = problem.t0 - self._warm["t0"]
            tau = ts + shift
            inside = tau <= self.horizon
            old = self._warm["points"]
            pos = np.empty((len(ts), 2))
            pos[inside] = self.basis.basis(tau[inside]) @ old
            end = self.basis.basis([self.horizon]) @ old
            end_v = self.basis.basis([self.horizon], 1) @ old
            pos[~inside] = end + end_v * (tau[~inside] - self.horizon)[:, None]
            pos += (x0 - pos[0])[None]  # re-anchor at the actual start
            speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) / self.dt
            if speed.min() < v_min:
                pos += v_min * ts[:, None] * np.array([math.cos(th), math.sin(th)])[None]
            return pos
        if name == "cold_slow":  # creep along the heading: the guess for waiting
            return x0 + v_min * ts[:, None] * np.array([math.cos(th), math.sin(th)])[None]
        return self._best_cold_guess(problem, target, ctx)

    def _pursuit(self, x0, heading: float, via, target, speed: float) -> np.ndarray:
        """Sample positions (N+1, 2) of the car driving at `speed` m/s toward `via` (until within 0.3 m), then toward
        `target`, turning at most 0.8 omega_max: a Dubins-feasible curve, never at zero speed."""
        v_min = 0.1 * self.robot.v_max
        pos = np.empty((self.n_steps + 1, 2))
        x, y = float(x0[0]), float(x0[1])
        aim = via if via is not None else target
        w_max = 0.8 * self.robot.omega_max
        for k in range(self.n_steps + 1):
            pos[k] = x, y
            if via is not None and math.hypot(aim[0] - x, aim[1] - y) < 0.3:
                aim = target
            bearing = math.atan2(aim[1] - y, aim[0] - x)
            turn = min(max(math.remainder(bearing - heading, 2 * math.pi) / self.dt, -w_max), w_max)
            remaining = math.hypot(target[0] - x, target[1] - y)
            v = max(v_min, min(speed, remaining / self.dt))
            heading += turn * self.dt
            x += v * self.dt * math.cos(heading)
            y += v * self.dt * math.sin(heading)
        return pos

    def _best_cold_guess(self, problem: Problem, target, ctx) -> np.ndarray:
        """The least-colliding of a few Dubins-feasible guesses: straight for the target, or around a via point
        0.6 or 1.2 m to either side of the way there, at 0.8, 0.4 and 0.15 v_max; ties go to the one ending
        nearest the target. Scored on the distance grids (cheap), so IPOPT starts outside the sets if it can."""
        x0, th = problem.state[:2], problem.state[2]
        to = np.asarray(target, dtype=float) - x0
        dist = float(np.hypot(*to))
        ahead = to / dist if dist > 1e-9 else np.array([math.cos(th), math.sin(th)])
        side = np.array([-ahead[1], ahead[0]])
        mid = x0 + ahead * min(dist, self.robot.v_max * self.horizon) / 2
        vias = [None] + [mid + off * side for off in (-1.2, -0.6, 0.6, 1.2)]
        guesses = [self._pursuit(x0, th, via, target, f * self.robot.v_max) for via in vias
                   for f in (0.8, 0.4, 0.15)]
        pos = np.stack(guesses)  # (G, N+1, 2)
        short_h = np.maximum(ctx["margin_h"] - ctx["humans"].lookup(pos[:, 1:]), 0).sum(axis=1)
        short_o = np.maximum(ctx["margin_o"] - ctx["obstacles"].lookup(pos[:, 1:].reshape(-1, 1, 2))[:, 0]
                             .reshape(len(guesses), -1), 0).sum(axis=1)
        end = np.hypot(*(pos[:, -1] - target).T)
        best = int(np.lexsort((end, np.round(short_h + short_o, 3)))[0])
        return guesses[best]

    def _limit_speed(self, points: np.ndarray, cap: float) -> np.ndarray:
        """Control points (n, 2) whose derivative control points are at most `cap` m/s (a guess repair: each
        too-long control-polygon leg is shortened and every later point moved with it)."""
        pts = points.copy()
        scale = np.abs(self._deriv[np.arange(len(pts) - 1), np.arange(1, len(pts))])  # 3 / knot span per leg
        for i in range(1, len(pts) - 1):
            leg = pts[i + 1] - pts[i]
            speed = scale[i] * float(np.hypot(*leg))
            if speed > cap:
                pts[i + 1:] += (leg * (cap / speed) - leg)[None]
        return pts

    def _attempt(self, problem: Problem, times: np.ndarray, name: str, ctx: dict) -> Attempt:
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
        args = dict(x0=x_init, p=ctx["params"], lbg=ctx["lbg"], ubg=ctx["ubg"],
                    lbx=np.concatenate([np.full(self._n_free, -np.inf), np.zeros(2 * self.n_steps)]),
                    ubx=np.full(self._n_x, np.inf))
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

    def _shifted_duals(self, shift: float) -> tuple[np.ndarray, np.ndarray]:
        """The previous multipliers moved `shift` seconds ahead: per-sample rows by whole samples (the tail
        repeats the last sample), per-control-point rows by whole knot intervals."""
        lam_g, lam_x = self._warm["lam_g"].copy(), self._warm["lam_x"].copy()
        m = int(round(shift / self.dt))
        knot = self.basis.knots[4] - self.basis.knots[3]
        mc = int(round(shift / knot))

        def shift_block(v, by):
            if by <= 0 or len(v) == 0:
                return v
            by = min(by, len(v) - 1)
            return np.concatenate([v[by:], np.repeat(v[-1:], by)])

        for name, sl in self._rows.items():
            lam_g[sl] = shift_block(lam_g[sl], mc if name == "speed" else (0 if name == "turn0" else m))
        n_free, N = self._n_free, self.n_steps
        lam_x[n_free:n_free + N] = shift_block(lam_x[n_free:n_free + N], m)
        lam_x[n_free + N:] = shift_block(lam_x[n_free + N:], m)
        return lam_g, lam_x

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
