"""The joint (position, belief) dynamics of a person for the BA-FRS: `BAFRSSystem`.

Joint state z = (h_x, h_y, P_1, ..., P_{K-1}) (metres, probabilities; P_K = 1 - sum). The person may take
any heading that is at least δ-likely under the belief at z, u in U(z) = {u : sum_k P_k P(u | x; λ_k) >= δ},
and the belief moves with the observations: dP_k/dt = gamma (P+_k(u) - P_k) + rate (ref_k - P_k).
The Hamiltonian H(z, p) = max over U(z) and speeds v in [v_lo, v_hi] of [v p_x cos u + v p_y sin u +
sum_k p_{P_k} dP_k/dt]; the speed band is the model's [min_speed, speed] (one speed by default), and the maximum
over v is v_hi where p_xy . e_u >= 0, v_lo otherwise.

Where no heading is δ-likely (δ above the mixture's peak), nothing can be excluded and every heading is allowed.
Headings are discretised at n_headings samples u_j; sample j is allowed when the mixture's maximum over
[u_{j-1}, u_{j+1}] reaches δ (exact for unimodal likelihoods: the peak is used where it falls in the
window), so the discrete set contains the true one dilated by a full sample spacing. The top speed is inflated by
(1 + Δ²/2), which bounds the second-order error of the sampled maximum in the position part; a lowest speed below
the top one is deflated by the same factor (the conservative side where the dot product is negative).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from .bafrs_kernels import bafrs_dissipation, bafrs_hamiltonian, bafrs_hamiltonian_serial
from .bafrs_tables import MixtureTables
from .errors import GridError, ModelError
from .grid import Grid
from .intrinsic import MixingToward
from .solver import PARALLEL_MIN_CELLS
from .systems import System


def speed_band(human) -> tuple:
    """(v_hi, v_lo): the top and lowest walking speeds (m/s) of a model (`speed`, and `min_speed` if it has one).

    Raises ModelError when min_speed is not in [0, speed]."""
    v_hi = float(human.speed)
    v_lo = float(getattr(human, "min_speed", v_hi))
    if not (math.isfinite(v_lo) and 0.0 <= v_lo <= v_hi):
        raise ModelError(f"min_speed must be a speed in [0, speed = {v_hi:g}] m/s, got {v_lo!r}")
    return v_hi, v_lo


def _window_max(model, headings, positions, L):
    """Max of each λ's likelihood over [u_{j-1}, u_{j+1}]: (M, nh, K), exact for unimodal likelihoods.

    The window maximum of a unimodal density is at a window end unless the mode lies inside it, where
    it is the modal density; a model without a single mode (nan mean) uses the sampled ends only.
    """
    Lm = np.maximum(L, np.maximum(np.roll(L, 1, axis=1), np.roll(L, -1, axis=1)))
    mu = np.asarray(model.mean_headings(positions), dtype=float)  # (M, K)
    dh = headings[1] - headings[0]
    for k in range(L.shape[2]):
        ok = np.flatnonzero(np.isfinite(mu[:, k]))
        if len(ok) == 0:
            continue
        d = np.angle(np.exp(1j * (headings[None, :] - mu[ok, k][:, None])))
        inside = np.abs(d) <= dh * (1 + 1e-9)
        peak = np.asarray(model.likelihood_at(mu[ok, k], positions[ok]), dtype=float)[:, k]
        sub = Lm[ok, :, k]
        Lm[ok, :, k] = np.where(inside, np.maximum(sub, peak[:, None]), sub)
    return Lm


class BAFRSSystem(System):
    """The joint (position, belief) dynamics of a person under δ-likely headings, on a given grid.

    Per-cell likelihoods are computed once here, so a new belief, δ or grid never recompiles the kernels.

    Parameters
    ----------
    human : HumanModel
        The person's heading model with K = `human.n_lambda` hypotheses and a speed (m/s), or a speed band
        [`human.min_speed`, `human.speed`] (m/s).
    grid : Grid
        The (K + 1)-D grid with axes (h_x, h_y, P_1, ..., P_{K-1}): position in m, then the first K - 1
        probabilities of the belief (all belief axes with the same number of points).
    delta : float
        Density threshold δ >= 0, 1/rad: the allowed headings are those whose predicted density is at least δ.
    gamma : float
        Observation rate γ >= 0, 1/s (the Bayesian belief update's rate).
    n_headings : int
        Number of headings sampled on [-π, π), at least 8.
    intrinsic : MixingToward, optional
        An intrinsic belief change (its `rate`, 1/s, and `reference` belief); default none.

    Raises
    ------
    GridError
        When the grid's dimension does not match K or the belief axes differ in size.
    ModelError
        When `delta`, `gamma` or `n_headings` is out of range.
    """

    def __init__(self, human, grid: Grid, delta: float, gamma: float = 1.0, n_headings: int = 72,
                 intrinsic=None):
        K = int(human.n_lambda)
        if grid.ndim != 2 + (K - 1):
            raise GridError(f"a BA-FRS over {K} hypotheses needs a {K + 1}-D grid (x, y and {K - 1} belief axes), "
                            f"got {grid.ndim}-D")
        if not (np.isfinite(delta) and delta >= 0):
            raise ModelError(f"delta must be a non-negative density threshold (1/rad), got {delta}")
        if not (np.isfinite(gamma) and gamma >= 0):
            raise ModelError(f"gamma must be a non-negative observation rate (1/s), got {gamma}")
        if int(n_headings) < 8:
            raise ModelError(f"n_headings must be at least 8, got {n_headings}")
        nb = grid.shape[2:]
        if len(set(nb)) > 1:
            raise GridError(f"all belief axes must have the same number of cells, got {nb}")
        self.human, self.grid, self.K = human, grid, K
        self.delta, self.gamma = float(delta), float(gamma)
        self.ndim_min = grid.ndim
        nh = int(n_headings)
        self.headings = -np.pi + 2 * np.pi * np.arange(nh) / nh
        dh = 2 * np.pi / nh
        self.v_hi, self.v_lo = speed_band(human)
        v_eff = self.v_hi * (1.0 + dh * dh / 2.0)
        # the lowest speed matters where the dot product is negative: deflated there (the conservative side); one
        # speed (v_lo = v_hi) keeps the single-speed kernel of v_eff in every direction
        v_lo_eff = self.v_lo / (1.0 + dh * dh / 2.0) if self.v_lo < self.v_hi else v_eff
        self.ev = np.ascontiguousarray(np.stack([v_eff * np.cos(self.headings), v_eff * np.sin(self.headings)], 0))
        self.evlo = np.ascontiguousarray(np.stack([v_lo_eff * np.cos(self.headings),
                                                   v_lo_eff * np.sin(self.headings)], 0))
        X, Y = np.meshgrid(grid.axes[0], grid.axes[1], indexing="ij")
        pos = np.stack([X.ravel(), Y.ravel()], axis=1)
        L = np.asarray(human.likelihood(self.headings, pos), dtype=float)
        self.Lc = np.ascontiguousarray(np.transpose(L, (0, 2, 1)))
        self.Lm = np.ascontiguousarray(np.transpose(_window_max(human, self.headings, pos, L), (0, 2, 1)))
        self.baxes = np.ascontiguousarray(np.stack(grid.axes[2:], 0)) if K > 1 else np.zeros((1, 1))
        if intrinsic is not None:
            if not isinstance(intrinsic, MixingToward):
                raise ModelError(f"the BA-FRS supports intrinsic=None or a reach.MixingToward (k(P) = rate (ref - P)), "
                                 f"got {intrinsic!r}")
            self.mix_rate = float(intrinsic.mixing_rate)
            self.mix_ref = np.ascontiguousarray(np.asarray(intrinsic.reference, dtype=float)[:K])
        else:
            self.mix_rate, self.mix_ref = 0.0, np.zeros(K)
        self.shape_arr = np.array(grid.shape, dtype=np.int64)
        self.Lc32, self.Lm32, self.ev32, self.evlo32 = (a.astype(np.float32) for a in (self.Lc, self.Lm, self.ev,
                                                                                       self.evlo))
        if self.v_lo >= self.v_hi:  # one speed: the kernels skip the band's second dot product (an empty evlo)
            self.evlo32 = np.zeros((2, 0), dtype=np.float32)
        self._alpha = None
        #: evaluate `hamiltonian_cells` from per-cell heading tables kept while the cells stay the same
        #: (`reach.bafrs_tables`); False recomputes them at every call (the same H up to float32 rounding)
        self.tabulate = True
        self._tables = MixtureTables(self)

    def check_grid(self, grid):
        """Check that `grid` is the grid the system was built for.

        Parameters
        ----------
        grid : Grid
            The grid of a solve.

        Raises
        ------
        GridError
            When it is another grid (the likelihood tables are per cell of the system's grid).
        """
        if grid is not self.grid and (grid.shape != self.grid.shape or grid.lo != self.grid.lo):
            raise GridError("a BAFRSSystem must be solved on the grid it was built for")

    def dissipation(self, grid):
        """Per-cell bounds max over the allowed headings of |f_i(z, u)|, the Lax-Friedrichs dissipation.

        Parameters
        ----------
        grid : Grid
            The system's grid.

        Returns
        -------
        numpy.ndarray, shape (ndim, *grid.shape)
            Bounds per axis: m/s on the position axes, 1/s on the belief axes (computed once, then cached).
        """
        if self._alpha is None:
            out = np.empty((grid.ndim, grid.size))
            bafrs_dissipation(self.shape_arr, self.baxes, self.Lc, self.Lm, self.ev, self.delta,
                              self.gamma, self.mix_rate, self.mix_ref, out)
            self._alpha = out
        return self._alpha.reshape((grid.ndim,) + grid.shape)

    def hamiltonian(self, grid, box, t, p):
        """The Hamiltonian H(z, p) on a box of cells.

        Parameters
        ----------
        grid : Grid
            The system's grid.
        box : tuple of slice
            The box of cells, one slice per axis.
        t : float
            Time, s (the dynamics are time-invariant).
        p : numpy.ndarray, shape (ndim, *box_shape)
            Costates (gradients of V) at the box's cells.

        Returns
        -------
        numpy.ndarray, shape box_shape
            H at each cell of the box.
        """
        bshape = p.shape[1:]
        pf = np.ascontiguousarray(p.reshape(grid.ndim, -1))
        out = np.empty(pf.shape[1])
        kernel = bafrs_hamiltonian if out.size >= PARALLEL_MIN_CELLS and numba.get_num_threads() > 1 \
            else bafrs_hamiltonian_serial
        kernel(pf, np.array(bshape, dtype=np.int64), np.array([b.start for b in box], dtype=np.int64),
               _NO_CELLS, self.shape_arr, self.baxes, self.Lc32, self.Lm32, self.ev32, self.evlo32, self.delta,
               self.gamma, self.mix_rate, self.mix_ref, out)
        return out.reshape(bshape)

    def hamiltonian_cells(self, grid, cells, t, p):
        """The Hamiltonian at scattered cells (the narrow band).

        Parameters
        ----------
        grid : Grid
            The system's grid.
        cells : numpy.ndarray of int64, shape (n,)
            Flat (C-order) grid indices.
        t : float
            Time, s (the dynamics are time-invariant).
        p : numpy.ndarray, shape (ndim, n)
            Costates (gradients of V) at those cells.

        Returns
        -------
        numpy.ndarray, shape (n,)
            H(z, p) at each cell.
        """
        out = np.empty(len(cells))
        if len(cells) == 0:
            return out
        parallel = out.size >= PARALLEL_MIN_CELLS and numba.get_num_threads() > 1
        cells = np.ascontiguousarray(cells, dtype=np.int64)
        if self.tabulate and MixtureTables.fits(self, len(cells)):
            # the band's cells stay the same between rebuilds: their heading tables are computed once
            return self._tables.hamiltonian(cells, p, parallel)
        kernel = bafrs_hamiltonian if parallel else bafrs_hamiltonian_serial
        kernel(p, self.shape_arr, self.shape_arr * 0, cells, self.shape_arr, self.baxes, self.Lc32, self.Lm32,
               self.ev32, self.evlo32, self.delta, self.gamma, self.mix_rate, self.mix_ref, out)
        return out


_NO_CELLS = np.zeros(0, dtype=np.int64)
