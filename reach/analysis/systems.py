"""The HJ systems of the analysis: the 1-D belief system and the joint (x, y, q) system (its kernels in
`reach.analysis.joint_kernels`)."""
from __future__ import annotations

import numpy as np

from ..controls import allowed_arcs_many
from ..errors import GridError
from ..grid import Grid
from ..model_inputs import as_positions
from ..systems import System
from .closed_form import _arc_headings, _flow_rate, _no_allowed_heading
from .joint_kernels import joint_dissipation, joint_hamiltonian


class BeliefSystem(System):
    """q' = gamma q (1 - q) (r - 1) / (1 + (r - 1) q) on a 1-D grid over q = P(λ*), r in [r_slow, r_fast].

    Position-independent policies: f grows with r at every q, so max / min over the allowed headings is taken
    over the two extremal headings only, given by their likelihoods (ls, lo) = (P(u|λ*), P(u|λ')):
    H(q, p) = max (control "max") or min ("min") of p f(q, fast) and p f(q, slow).

    Dissipation: |dH/dp| is f(q, fast) or f(q, slow) depending on the sign of p. With `monotone=True` the bound
    is the rate the Hamiltonian uses for p >= 0 only (the fast rate for "max", the slow one for "min"): valid
    because the value functions of the analysis, W = target - q at τ = 0, stay non-increasing in q (1-D flows
    preserve order, so a larger belief reaches the target no later), hence p = -dW/dq >= 0 in the backward
    solve. This removes the stiff part of the t_max computation: the slow front no longer carries the
    dissipation (and the CFL step) of the fast rate (9 times the slow one at the paper's prior, 27 near q = 0).
    `negative_costate` records the most negative p seen (a check of the assumption).
    """

    def __init__(self, fast, slow, gamma: float = 1.0, control: str = "max", monotone: bool = False):
        self.fast = (float(fast[0]), float(fast[1]))
        self.slow = (float(slow[0]), float(slow[1]))
        self.gamma = float(gamma)
        self.control = self._check_control(control)
        self.monotone = bool(monotone)
        self.negative_costate = 0.0
        self._tables = {}

    def _rates(self, grid):
        key = (grid.lo, grid.hi, grid.shape)
        if key not in self._tables:
            q = grid.axes[0]
            a = _flow_rate(q, self.fast[0], self.fast[1], self.gamma)
            b = _flow_rate(q, self.slow[0], self.slow[1], self.gamma)
            if self.monotone:
                alpha = np.abs(np.maximum(a, b) if self.control == "max" else np.minimum(a, b))
            else:
                alpha = np.maximum(np.abs(a), np.abs(b))
            self._tables = {key: (a, b, alpha.reshape(1, -1))}
        return self._tables[key]

    def dissipation(self, grid):
        return self._rates(grid)[2]

    def hamiltonian(self, grid, box, t, p):
        a, b, _ = self._rates(grid)
        a, b = a[box[0]], b[box[0]]
        p0 = p[0]
        if self.monotone:
            self.negative_costate = min(self.negative_costate, float(p0.min()))
        pa, pb = p0 * a, p0 * b
        return np.maximum(pa, pb) if self.control == "max" else np.minimum(pa, pb)

    def __repr__(self):
        return (f"BeliefSystem(fast={self.fast}, slow={self.slow}, gamma={self.gamma}, control={self.control!r}, "
                f"monotone={self.monotone})")


class JointBeliefSystem(System):
    """(x, y, q) dynamics under the headings δ-likely under λ*: x' = v (cos u, sin u), q' as in `BeliefSystem`.

    grid axes (h_x, h_y, q = P(λ*)). At every (x, y) cell the allowed arcs {u : P(u|x;λ*) >= δ} are found exactly
    (`reach.allowed_arcs_many`) and sampled by `n_headings` headings, arc ends included; H = max (control "max")
    or min ("min") over them of p . f. Sampling inside the true set never adds a heading that is not allowed.
    `hamiltonian_kernel` is the compiled kernel that evaluates H (`reach.analysis.joint_kernels`).
    """

    ndim_min = 3
    hamiltonian_kernel = staticmethod(joint_hamiltonian)

    def __init__(self, human, lam: int, grid: Grid, delta: float, gamma: float = 1.0, control: str = "max",
                 n_headings: int = 48, arc_samples: int = 180):
        if grid.ndim != 3:
            raise GridError(f"the joint belief analysis needs an (x, y, P(λ*)) grid, got {grid.ndim}-D")
        self.human, self.lam, self.grid = human, int(lam), grid
        self.delta, self.gamma = float(delta), float(gamma)
        self.control = self._check_control(control)
        self.n_headings = int(n_headings)
        X, Y = np.meshgrid(grid.axes[0], grid.axes[1], indexing="ij")
        pos = np.stack([X.ravel(), Y.ravel()], axis=1)
        self.headings = headings_for(human, self.lam, pos, delta, self.n_headings, arc_samples)
        if np.all(np.isnan(self.headings)):
            raise _no_allowed_heading(human, self.lam, delta, " anywhere on the grid")
        nxy, nh = self.headings.shape
        none = np.isnan(self.headings[:, 0])
        u = np.where(np.isnan(self.headings), 0.0, self.headings)
        L = np.asarray(human.likelihood_at(u.ravel(), np.repeat(pos, nh, axis=0)), dtype=float).reshape(nxy, nh, -1)
        self.Ls = np.ascontiguousarray(L[:, :, self.lam])
        self.Lo = np.ascontiguousarray(L[:, :, 1 - self.lam])
        v = float(human.speed)
        self.ev = np.ascontiguousarray(np.stack([v * np.cos(u), v * np.sin(u)], axis=1))
        # a cell without allowed headings: the person cannot be there under λ*; keep it inert (f = 0)
        self.ev[none] = 0.0
        self.Ls[none] = 1.0
        self.Lo[none] = 1.0
        self.Dl = np.ascontiguousarray(self.Ls - self.Lo)
        self.qaxis = np.ascontiguousarray(grid.axes[2])
        self.gq = np.ascontiguousarray(self.gamma * self.qaxis * (1.0 - self.qaxis))
        self._alpha = None

    def with_control(self, control: str) -> JointBeliefSystem:
        """The same system (shared tables) with the other control."""
        other = object.__new__(JointBeliefSystem)
        other.__dict__.update(self.__dict__)
        other.control = self._check_control(control)
        return other

    def check_grid(self, grid):
        if grid is not self.grid and (grid.shape != self.grid.shape or grid.lo != self.grid.lo):
            raise GridError("a JointBeliefSystem must be solved on the grid it was built for")

    def dissipation(self, grid):
        if self._alpha is None:
            nx, ny, nq = grid.shape
            out = np.empty((3, nx, ny, nq))
            joint_dissipation(nx, ny, self.qaxis, self.gq, self.ev, self.Lo, self.Dl, out)
            self._alpha = out
        return self._alpha

    def hamiltonian(self, grid, box, t, p):
        bshape = p.shape[1:]
        pf = np.ascontiguousarray(p.reshape(3, -1))
        out = np.empty(pf.shape[1])
        self.hamiltonian_kernel(pf, np.array([b.start for b in box], dtype=np.int64),
                                np.array(bshape, dtype=np.int64), grid.shape[1], self.qaxis, self.gq, self.ev,
                                self.Lo, self.Dl, self.control == "max", out)
        return out.reshape(bshape)

    def __repr__(self):
        return (f"JointBeliefSystem({self.human!r}, λ*={self.lam}, delta={self.delta}, gamma={self.gamma}, "
                f"control={self.control!r})")


def headings_for(human, lam, positions, delta, n_headings: int = 48, arc_samples: int = 180) -> np.ndarray:
    """Allowed heading samples {u : P(u|x;λ*) >= δ} at each position: (M, 2) -> (M, n_headings), nan where none."""
    pos = as_positions(positions)
    onehot = np.zeros(human.n_lambda)
    onehot[lam] = 1.0
    arcs = allowed_arcs_many(human, onehot, pos, delta, n_samples=arc_samples)
    return _arc_headings(arcs, n_headings)
