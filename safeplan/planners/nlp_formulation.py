"""The NLP of `NLPPlanner` as CasADi expressions: decision variables, parameters, cost, rows and their derivatives.

`formulate` builds it once for a given structure (control points, samples, grid sizes, limits, weights); every
value that changes between calls (the start, the target, the distance grids, the margins) is a parameter. The
layout of the variables, rows and parameters is described in the `nlp` module docstring:

- variables x (n_x,) = the free control points (n - 2, 2), column-major, then one slack per human row (N) and
  one per obstacle row (N);
- parameters p = [small parameters (`Layout`), the N human grids' coefficients (G * G each, column-major),
  the obstacle grid's coefficients (Gs * Gs)];
- rows g in the order of `Formulation.rows`, bounds `lbg`, `ubg` (the `turn0` bounds are set per call).

The distance rows read each sample's 4 x 4 coefficient patch through one MX gather node (indices piecewise
constant in x) and a hand-written cubic B-spline value, gradient and Hessian; the rest is one SX function.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np


class Layout:
    """Named blocks of one flat parameter vector: `add` a block, `split` a symbol into blocks, `pack` values."""

    def __init__(self):
        self.sizes: dict[str, tuple] = {}
        self.total = 0

    def add(self, name: str, size: int):
        """Append block `name` of `size` entries."""
        self.sizes[name] = (self.total, size)
        self.total += size

    def split(self, sym):
        """The blocks of a symbol (total,) as a dict of slices of it."""
        return {k: sym[s:s + n] for k, (s, n) in self.sizes.items()}

    def pack(self, values: dict) -> np.ndarray:
        """The flat vector (total,) of the blocks' values (each raveled column-major)."""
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


@dataclass(frozen=True)
class NLPStructure:
    """Everything that fixes the NLP's symbols (two planners with equal structures can share one built NLP).

    Attributes
    ----------
    b0, b1, b2 : numpy.ndarray of float, shape (N+1, n)
        The spline basis and its first and second time derivatives at the sample times (1, 1/s, 1/s^2).
    deriv : numpy.ndarray of float, shape (n-1, n)
        The map from control points to the derivative's control points (1/s).
    n_steps : int
        N, the samples after the start.
    dt : float
        Sample step (s).
    grid_size, obstacle_grid_size : int
        Nodes per side of the human grids and of the obstacle grid.
    v_max, omega_max : float
        The car's limits (m/s, rad/s).
    creep_speed : float
        v_eps (m/s) of the turn-rate and heading rows.
    goal_smoothing : float
        epsilon (m) of the smoothed distance to the target.
    weights : tuple of (str, float)
        progress, terminal, accel, stop and penalty weights.
    """

    b0: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    deriv: np.ndarray
    n_steps: int
    dt: float
    grid_size: int
    obstacle_grid_size: int
    v_max: float
    omega_max: float
    creep_speed: float
    goal_smoothing: float
    weights: tuple

    def key(self) -> tuple:
        """A hashable key equal for equal structures (arrays by their bytes)."""
        arrays = tuple(np.ascontiguousarray(a, dtype=float).tobytes() for a in (self.b0, self.b1, self.b2,
                                                                                 self.deriv))
        return arrays + (self.n_steps, self.dt, self.grid_size, self.obstacle_grid_size, self.v_max,
                         self.omega_max, self.creep_speed, self.goal_smoothing, self.weights)


@dataclass(frozen=True)
class Formulation:
    """The built NLP (see the module docstring for the layouts).

    Attributes
    ----------
    problem : dict
        nlpsol's {"x", "p", "f", "g"} (MX).
    derivatives : dict
        nlpsol's "grad_f", "jac_g" and "hess_lag" options (CasADi Functions of x, p (and the multipliers)).
    layout : Layout
        The small parameters at the front of p.
    rows : dict of str to slice
        The rows of g by name: speed, turn0, turn_pos, turn_neg, head_pos, head_neg, human, obstacle.
    lbg, ubg : numpy.ndarray of float
        The rows' bounds (turn0's are set per call).
    n_x : int
        Number of variables.
    n_free : int
        Number of control-point variables, 2 (n - 2).
    coefficient_sizes : tuple of int
        (G * G * N, Gs * Gs): the grid coefficients after the small parameters in p.
    compiled_status : str
        Whether the core functions are compiled C (`nlp_compiled.compile_core`'s report).
    """

    problem: dict
    derivatives: dict
    layout: Layout
    rows: dict
    lbg: np.ndarray
    ubg: np.ndarray
    n_x: int
    n_free: int
    coefficient_sizes: tuple
    compiled_status: str = "not compiled: not asked (compiled=False)"


def formulate(s: NLPStructure, compiled: bool = False) -> Formulation:
    """Build the NLP for a structure: an SX core (cost, rows, derivatives) fed by an MX gather of the patches.

    The grid coefficients (tens of thousands of numbers) are parameters, but only the 16 coefficients around
    each sample enter the SX core, so IPOPT's exact Hessian stays as cheap as without them.

    Parameters
    ----------
    s : NLPStructure
        The structure.
    compiled : bool, optional
        Evaluate the four SX core functions as compiled C (`nlp_compiled.compile_core`; the SX functions when
        that fails); default False.

    Returns
    -------
    Formulation
        The expressions, derivative Functions, row slices and bounds.
    """
    n, N, G, Gs = s.b0.shape[1], s.n_steps, s.grid_size, s.obstacle_grid_size
    w = dict(s.weights)
    lay = Layout()
    for name, size in (("x0", 2), ("p1", 2), ("hd", 2), ("goal", 2), ("stop", 1), ("margin_h", N),
                       ("margin_o", 1), ("h_org", 2 * N), ("h_inv", N), ("o_org", 2), ("o_inv", 1)):
        lay.add(name, size)
    n_free = 2 * (n - 2)
    n_x = n_free + 2 * N

    xs = ca.SX.sym("x", n_x)
    ps = ca.SX.sym("p", lay.total)
    par = lay.split(ps)
    free = ca.reshape(xs[:n_free], n - 2, 2)
    s_h = xs[n_free:n_free + N]
    s_o = xs[n_free + N:]
    pts = ca.vertcat(ca.reshape(par["x0"], 1, 2), ca.reshape(par["p1"], 1, 2), free)
    pos = ca.sparsify(ca.DM(s.b0)) @ pts
    vel = ca.sparsify(ca.DM(s.b1)) @ pts
    acc = ca.sparsify(ca.DM(s.b2)) @ pts
    qd = ca.sparsify(ca.DM(s.deriv)) @ pts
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
    tan_turn = math.tan(min(s.omega_max * s.dt, 1.4))
    # both rows of a pair vanish with the speed (degenerate constraints: IPOPT's multipliers blow up when the
    # robot waits); below a creep speed v_eps they are relaxed by omega v_eps^2 (tan v_eps^2), which the car
    # can honour anyway: at zero speed it may turn on the spot
    v_eps2 = s.creep_speed ** 2
    prev_dir = ca.vertcat(hd, vel[1:N, :])
    nxt = vel[1:, :]
    rows = {
        "speed": (ca.sum2(qd[1:, :] ** 2), -ca.inf, s.v_max ** 2),
        "turn0": (_cross(hd, acc[0:1, :]), None, None),  # bounds +-omega_max v0 at solve time
        "turn_pos": (s.omega_max * (v2[1:] + v_eps2) - _cross(vel[1:, :], acc[1:, :]), 0, ca.inf),
        "turn_neg": (s.omega_max * (v2[1:] + v_eps2) + _cross(vel[1:, :], acc[1:, :]), 0, ca.inf),
        "head_pos": (tan_turn * (_dot(prev_dir, nxt) + v_eps2) - _cross(prev_dir, nxt), 0, ca.inf),
        "head_neg": (tan_turn * (_dot(prev_dir, nxt) + v_eps2) + _cross(prev_dir, nxt), 0, ca.inf),
        "human": (d_h + s_h - par["margin_h"], 0, ca.inf),
        "obstacle": (d_o + s_o - par["margin_o"], 0, ca.inf),
    }
    g_parts, lbg, ubg, row_slices = [], [], [], {}
    start = 0
    for name, (expr, lo, hi) in rows.items():
        size = expr.shape[0]
        row_slices[name] = slice(start, start + size)
        start += size
        g_parts.append(expr)
        lbg.append(np.full(size, -np.inf if lo is None else float(lo)))
        ubg.append(np.full(size, np.inf if hi is None else float(hi)))
    goal = ca.repmat(ca.reshape(par["goal"], 1, 2), N, 1)
    dist = ca.sqrt(ca.sum2((pos[1:, :] - goal) ** 2) + s.goal_smoothing ** 2)
    cost = (w["progress"] * ca.sum1(dist) / N + w["terminal"] * dist[N - 1]
            + w["accel"] * s.dt * ca.sum1(ca.sum2(acc ** 2))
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
    b0f = ca.sparsify(ca.DM(s.b0[1:, 2:]))  # sample positions 1..N from the free control points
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
    status = "not compiled: not asked (compiled=False)"
    if compiled:
        from .nlp_compiled import compile_core
        (core_fg, core_grad, core_jac, core_hess), status = compile_core([core_fg, core_grad, core_jac, core_hess])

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
    g_, jac_mx = core_jac(x, p_small, *patches)
    hess_mx = core_hess(x, p_small, *patches, mlam_f, mlam_g)
    derivatives = {
        "grad_f": ca.Function("grad_f", [x, p], [f_, grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("jac_g", [x, p], [g_, jac_mx], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, p, mlam_f, mlam_g], [hess_mx],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])}
    return Formulation(problem={"x": x, "p": p, "f": f, "g": g}, derivatives=derivatives, layout=lay,
                       rows=row_slices, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg), n_x=n_x, n_free=n_free,
                       coefficient_sizes=(G * G * N, Gs * Gs), compiled_status=status)
