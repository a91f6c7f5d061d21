"""The belief-augmented forward reachable set (BA-FRS) of a person, and its predictor.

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
import time as _time
import warnings

import numba
import numpy as np
from numba import njit, prange

from .bafrs_tables import MixtureTables
from .beliefs import MixingToward, validate_belief_vector
from .errors import GridError, ModelError, ReachWarning
from .grid import Grid, check_memory, solve_bytes
from .occupancy import Occupancy, apply_edge_policy, check_on_edge, circumscribed_disk, window_pad
from .predictor import Predictor
from .reach_disk import clip_to_reach
from .schemes import maxnum32
from .solver import PARALLEL_MIN_CELLS, Settings, default_margin, solve
from .systems import System


@njit(cache=True, inline="always")
def _box_cell(c, shape, start, gshape):
    """The flat (C-order) grid index of cell c (C-order) of the box of shape `shape` starting at `start`."""
    nd = shape.shape[0]
    rem = c
    g = 0
    mult = 1
    for d in range(nd - 1, -1, -1):
        g += (rem % shape[d] + start[d]) * mult
        rem //= shape[d]
        mult *= gshape[d]
    return g


_CHUNK = 64


@njit(cache=True, inline="always")
def _next_index(g, prev, gshape, idx):
    """Set idx (ndim,) to the multi-index of flat (C-order) grid index g; idx holds that of `prev`.

    The band's cells come in runs along the last axis, so g is usually prev + 1 and one increment replaces
    the ndim integer divisions of a full decomposition."""
    nd = gshape.shape[0]
    if g == prev + 1 and idx[nd - 1] + 1 < gshape[nd - 1]:
        idx[nd - 1] += 1
        return
    rem = g
    for d in range(nd - 1, -1, -1):
        idx[d] = rem % gshape[d]
        rem //= gshape[d]


@njit(cache=True, inline="always")
def _belief_at(idx, gshape, baxes, K, P):
    """Fill P (K,) with the projected belief of the grid cell of multi-index idx; return its xy flat index."""
    s = 0.0
    for k in range(K - 1):
        v = min(max(baxes[k, idx[2 + k]], 0.0), 1.0)
        P[k] = v
        s += v
    if s > 1.0:
        for k in range(K - 1):
            P[k] /= s
        s = 1.0
    P[K - 1] = 1.0 - s
    return idx[0] * gshape[1] + idx[1]


def _bafrs_hamiltonian(p, shape, start, cells, gshape, baxes, Lc, Lm, ev, evlo, delta, gamma, mix_rate, mix_ref,
                       out):
    """H(z, p) for every cell of a box: p (ndim, ncells), shape/start (ndim,) of the box, out (ncells,);
    or, when `cells` (int64 flat grid indices) is not empty, for those cells (the narrow band).

    Lc (nxy, K, nh) likelihoods at the heading samples, Lm (nxy, K, nh) their window maxima,
    ev (2, nh) = v_hi_eff (cos u_j, sin u_j) and evlo (2, nh) = v_lo_eff (cos u_j, sin u_j) (or (2, 0) for one speed), all float32 (8 or 16
    headings per SIMD instruction). The speed is a control in [v_lo, v_hi]: s p_xy . e_j is linear in s, so its
    maximum is max(v_hi p_xy . e_j, v_lo p_xy . e_j) (v_hi where the dot product is >= 0, v_lo otherwise).
    H = drift + the maximum over allowed headings j of that + sum_k p_Pk gamma P+_k(u_j).
    Every loop over the headings is vectorised: the maxima use `maxnum32` (the builtin `max` is not). The
    cell's indices follow the previous cell's by one increment along runs; they and the belief are computed
    inline (through an inlined helper taking the arrays, LLVM no longer vectorised the heading loops).
    """
    ncell = out.shape[0]
    nh = ev.shape[1]
    K = Lc.shape[1]
    nd = gshape.shape[0]
    nchunk = (ncell + _CHUNK - 1) // _CHUNK
    d32 = np.float32(delta)
    for ch in prange(nchunk):
        P = np.empty(K)
        idx = np.empty(nd, dtype=np.int64)
        m = np.empty(nh, dtype=np.float32)
        mm = np.empty(nh, dtype=np.float32)
        val = np.empty(nh, dtype=np.float32)
        e0 = ev[0]
        e1 = ev[1]
        banded = evlo.shape[1] > 0  # an empty evlo: one speed
        l0 = evlo[0]
        l1 = evlo[1]
        prev = -2
        jrow = shape[nd - 1]  # the box's rows are runs of the grid too: g = prev + 1 within a row
        for c in range(ch * _CHUNK, min(ncell, (ch + 1) * _CHUNK)):
            if cells.shape[0] > 0:
                g = cells[c]
            elif jrow + 1 < shape[nd - 1]:
                g = prev + 1
                jrow += 1
            else:
                g = _box_cell(c, shape, start, gshape)
                jrow = c % shape[nd - 1]
            if g == prev + 1 and idx[nd - 1] + 1 < gshape[nd - 1]:
                idx[nd - 1] += 1
            else:
                rem = g
                for d in range(nd - 1, -1, -1):
                    idx[d] = rem % gshape[d]
                    rem //= gshape[d]
            prev = g
            s = 0.0
            for k in range(K - 1):
                v = min(max(baxes[k, idx[2 + k]], 0.0), 1.0)
                P[k] = v
                s += v
            if s > 1.0:
                for k in range(K - 1):
                    P[k] /= s
                s = 1.0
            P[K - 1] = 1.0 - s
            q = idx[0] * gshape[1] + idx[1]
            Lq = Lc[q]
            Mq = Lm[q]
            px = np.float32(p[0, c])
            py = np.float32(p[1, c])
            p0 = np.float32(P[0])
            L0 = Lq[0]
            M0 = Mq[0]
            for j in range(nh):
                m[j] = p0 * L0[j]
                mm[j] = p0 * M0[j]
            for k in range(1, K):
                pk = np.float32(P[k])
                Lk = Lq[k]
                Mk = Mq[k]
                for j in range(nh):
                    m[j] += pk * Lk[j]
                    mm[j] += pk * Mk[j]
            if banded:  # speeds in [v_lo, v_hi]: the larger end of the band's dot products
                for j in range(nh):
                    val[j] = maxnum32(px * e0[j] + py * e1[j], px * l0[j] + py * l1[j])
            else:
                for j in range(nh):
                    val[j] = px * e0[j] + py * e1[j]
            drift = 0.0
            for k in range(K - 1):
                pb = p[2 + k, c]
                drift += pb * (mix_rate * (mix_ref[k] - P[k]) - gamma * P[k])
                w = np.float32(pb * gamma * P[k])
                Lk = Lq[k]
                for j in range(nh):
                    val[j] += w * Lk[j] / (m[j] + np.float32(1e-30))
            best = np.float32(-3e38)
            free = np.float32(-3e38)
            for j in range(nh):
                free = maxnum32(free, val[j])
                best = maxnum32(best, val[j] if mm[j] >= d32 else np.float32(-3e38))
            # no δ-likely heading at this state: nothing can be excluded, every heading is allowed
            out[c] = drift + (best if best > -3e38 else free)


# one body, two compiled versions: boxes below reach.solver.PARALLEL_MIN_CELLS run serially (on a shared
# machine every parallel region waits for a time slice of each thread; see reach.solver)
bafrs_hamiltonian = njit(cache=True, parallel=True, fastmath=True, error_model="numpy")(_bafrs_hamiltonian)
bafrs_hamiltonian_serial = njit(cache=True, parallel=False, fastmath=True, error_model="numpy")(_bafrs_hamiltonian)


@njit(cache=True, parallel=True)
def bafrs_dissipation(gshape, baxes, Lc, Lm, ev, delta, gamma, mix_rate, mix_ref, out):
    """Per-cell bounds max over U(z) of |f_i(z, u)| on the whole grid: out (ndim, ncells)."""
    ncell = out.shape[1]
    nh = ev.shape[1]
    K = Lc.shape[1]
    nd = gshape.shape[0]
    nchunk = (ncell + _CHUNK - 1) // _CHUNK
    for ch in prange(nchunk):
        P = np.empty(K)
        idx = np.empty(nd, dtype=np.int64)
        ab = np.empty(max(K - 1, 1))
        for c in range(ch * _CHUNK, min(ncell, (ch + 1) * _CHUNK)):
            _next_index(c, -2, gshape, idx)
            q = _belief_at(idx, gshape, baxes, K, P)
            ax = 0.0
            ay = 0.0
            ab[:] = 0.0
            any_allowed = False
            for j in range(nh):
                mmax = 0.0
                for k in range(K):
                    mmax += P[k] * Lm[q, k, j]
                if mmax >= delta:
                    any_allowed = True
                    break
            for j in range(nh):
                mmax = 0.0
                m = 0.0
                for k in range(K):
                    mmax += P[k] * Lm[q, k, j]
                    m += P[k] * Lc[q, k, j]
                if mmax < delta and any_allowed:
                    continue
                ax = max(ax, abs(ev[0, j]))
                ay = max(ay, abs(ev[1, j]))
                if m > 1e-300:
                    for k in range(K - 1):
                        ab[k] = max(ab[k], abs(gamma * (P[k] * Lc[q, k, j] / m - P[k])))
            out[0, c] = ax
            out[1, c] = ay
            for k in range(K - 1):
                out[2 + k, c] = ab[k] + abs(mix_rate * (mix_ref[k] - P[k]))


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


def _check_times(times):
    """Prediction times (s) as a float64 (T,) array: one flat sequence of at least two finite, strictly
    increasing numbers (the first is the time of the measurement); ModelError naming the value otherwise."""
    try:
        t = np.asarray(times, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"prediction times must be a sequence of numbers (seconds), got {times!r}") from None
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ModelError(f"prediction times must be one flat sequence of at least two finite, strictly increasing "
                         f"numbers (seconds), got {times!r}")
    return t


def _check_position(position):
    """A position as a float64 (2,) array of finite metres; ModelError naming the value otherwise."""
    try:
        x = np.asarray(position, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"position must be two finite coordinates (metres), got {position!r}") from None
    if x.shape != (2,) or not np.all(np.isfinite(x)):
        raise ModelError(f"position must be two finite coordinates (metres), got {position!r}")
    return x


def check_initial_radius(r0: float, cell: float) -> None:
    """Raise when a disk of radius r0 (m) may hold no grid node of spacing `cell` (m): its set would be empty,
    and so would every prediction from it (an unsafe answer). r0 must be at least half a cell's diagonal."""
    if r0 < cell * math.sqrt(2.0) / 2.0:
        raise ModelError(f"r0 = {r0} m is smaller than half the diagonal of a {cell} m cell "
                         f"({cell * math.sqrt(2.0) / 2.0:.4g} m): the initial disk may hold no grid node and the "
                         f"prediction would be empty; raise r0 or refine the cell")


def window_axis(center: float, half_width: float, cell: float):
    """A grid axis of spacing `cell` covering [center - half_width, center + half_width], snapped to the
    world lattice (multiples of cell) so that predictions at nearby positions share grid points."""
    lo = math.floor((center - half_width) / cell) * cell
    hi = math.ceil((center + half_width) / cell) * cell
    n = round((hi - lo) / cell) + 1
    return lo, hi, n


# Narrow band of the predictors' default settings: half-width (cells) and what the stencils read beyond it. On
# the paper grid and on the default window its sets are within 0.003 cells of the full grid's (1/100 of a cell
# is the requirement); with extrapolated edges bands 8 to 11 stay at 0.010-0.011 cells and band 6 is at 0.019,
# with frozen edges band 9 is at 0.009, and the former default (active box, margin 8) is at 0.033
# (docs/guide/bafrs_numerics.md; tests/test_narrowband.py).
DEFAULT_BAND = 10
DEFAULT_BAND_EDGES = "freeze"


class BAFRSPredictor(Predictor):
    """Predicts where a person can be with the BA-FRS: `predict(position, belief, times) -> Occupancy`.

    Parameters
    ----------
    human : HumanModel
        The person's heading model (K = `human.n_lambda` hypotheses, speed in m/s; with a `min_speed` below
        `speed` the person walks at any speed in [min_speed, speed]).
    delta : float
        Density threshold δ >= 0, 1/rad (δ = 0 gives the full FRS).
    gamma : float
        Observation rate γ >= 0, 1/s.
    grid : Grid, optional
        A fixed (x, y, P_1..P_{K-1}) grid in world coordinates (m, then probabilities). Default: for each
        prediction a window of spacing `cell` centred on the person, of half-width
        r0 + speed * horizon + `pad`, times `belief_cells` points per belief axis over [0, 1].
    cell : float
        Spacing of the automatic window, m, > 0.
    pad : float
        Extra half-width of the automatic window, m; at least EDGE_CELLS + 1/2 cells are used, so the
        prediction never reaches the window's edge.
    belief_cells : int
        Points per belief axis of the automatic window, >= 5.
    r0 : float
        Radius of the initial disk around the measured position, m, > 0, at least half a cell's diagonal.
    belief_halfwidth : float
        Half-width of the initial belief box around the current belief (probability), > 0.
    n_headings : int
        Headings sampled on [-π, π), >= 8.
    intrinsic : MixingToward, optional
        An intrinsic belief change; default none.
    settings : Settings, optional
        Solver settings. Default: WENO5, RK2, set mode, local dissipation, box margin 8 and a narrow band of
        `DEFAULT_BAND` cells around the zero level set with frozen edges (`DEFAULT_BAND_EDGES`).
    belief_scale : float, optional
        m per unit of probability by which belief offsets are scaled in the initial values; default one belief
        cell to one position cell.
    margin : float, optional
        Outward buffer of every set, m; default `reach.default_margin` (one xy cell).
    on_edge : {"raise", "mark"}
        When the (x, y) projection reaches the edge of the grid (within `reach.occupancy.EDGE_CELLS` cells):
        raise a `reach.TruncatedPredictionError` naming the time and the grid, or mark the occupancy
        `truncated_from` that time.
    clip : bool
        Intersect every set with the exact full FRS, the disk of radius r0 + speed (t - t0) around the
        measurement (`reach.clip_to_reach`): it removes no reachable position, only the margin where the set
        reaches that disk.

    Raises
    ------
    ModelError
        When `human` is not a reach human model, or a number is out of range (the message names it).
    GridError
        When `r0` is too small for the grid spacing.

    Notes
    -----
    The initial set is the disk of radius r0 around the measured position times the belief box of
    half-width `belief_halfwidth` around the current belief (clipped to [0, 1]), grown by half a belief cell on
    each side and at least two cells wide, so that every node of the box lies at least half a cell inside. The occupancy is the projection onto (x, y) by a
    minimum over the belief axes, buffered outward by `margin`. At a time where the BA-FRS is empty (no
    δ-likely heading) the full FRS disk is used instead, with a `reach.ReachWarning`: the answer is never
    empty.
    """

    kind = "bafrs"

    def __init__(self, human, delta: float, gamma: float = 1.0, grid: Grid | None = None, cell: float = 0.1,
                 pad: float = 0.5, belief_cells: int = 41, r0: float = 0.1, belief_halfwidth: float = 0.2,
                 n_headings: int = 72, intrinsic=None, settings: Settings | None = None,
                 belief_scale: float | None = None, margin: float | None = None, on_edge: str = "raise",
                 clip: bool = True):
        self.on_edge = check_on_edge(on_edge)
        if not hasattr(human, "likelihood") or not hasattr(human, "n_lambda"):
            raise ModelError(f"human must be a reach human model with a likelihood, got {type(human).__name__}")
        if not (np.isfinite(delta) and delta >= 0):
            raise ModelError(f"delta must be a non-negative density threshold (1/rad), got {delta}")
        if not (np.isfinite(gamma) and gamma >= 0):
            raise ModelError(f"gamma must be a non-negative observation rate (1/s), got {gamma}")
        for name, val in (("cell", cell), ("r0", r0), ("belief_halfwidth", belief_halfwidth)):
            if not (np.isfinite(val) and val > 0):
                raise ModelError(f"{name} must be positive, got {val}")
        if int(belief_cells) < 5:
            raise ModelError(f"belief_cells must be at least 5, got {belief_cells}")
        check_initial_radius(r0, cell if grid is None else max(grid.spacing[:2]))
        self.human, self.delta, self.gamma = human, float(delta), float(gamma)
        self.K = int(human.n_lambda)
        self.grid, self.cell, self.pad = grid, float(cell), float(pad)
        self.belief_cells, self.r0 = int(belief_cells), float(r0)
        self.belief_halfwidth = float(belief_halfwidth)
        self.n_headings, self.intrinsic = int(n_headings), intrinsic
        self.settings = settings or Settings(scheme="weno5", integrator="rk2", mode="set", dissipation="local",
                                             box_margin=8, band=DEFAULT_BAND, band_edges=DEFAULT_BAND_EDGES)
        self.clip = bool(clip)
        self.belief_scale, self.margin = belief_scale, margin
        self.last_solution = None
        self.last_timing = {}
        self._system_cache = {}

    def grid_for(self, position, horizon: float) -> Grid:
        """The (x, y, belief...) grid used for a prediction.

        Parameters
        ----------
        position : array_like, shape (2,)
            Measured position (x, y), m.
        horizon : float
            Prediction horizon, s.

        Returns
        -------
        Grid
            The fixed `grid` when one was given, otherwise the automatic window around `position`.

        Raises
        ------
        GridError
            When `position` lies outside the fixed grid.
        """
        if self.grid is not None:
            if not self.grid.contains_point(position, dims=(0, 1)):
                raise GridError(f"position {tuple(position)} is outside the predictor's grid "
                                f"x in [{self.grid.lo[0]}, {self.grid.hi[0]}], y in [{self.grid.lo[1]}, {self.grid.hi[1]}]")
            return self.grid
        hw = self.r0 + float(self.human.speed) * horizon + window_pad(self.pad, self.cell)
        xs = window_axis(position[0], hw, self.cell)
        ys = window_axis(position[1], hw, self.cell)
        nb = self.belief_cells
        return Grid((xs[0], ys[0]) + (0.0,) * (self.K - 1), (xs[1], ys[1]) + (1.0,) * (self.K - 1),
                    (xs[2], ys[2]) + (nb,) * (self.K - 1))

    def system_for(self, grid: Grid) -> BAFRSSystem:
        """The BA-FRS system on a grid (cached for the last few grids).

        Parameters
        ----------
        grid : Grid
            A grid from `grid_for`.

        Returns
        -------
        BAFRSSystem
            The joint dynamics with this predictor's model, δ, γ, headings and intrinsic change.
        """
        key = (grid.lo, grid.hi, grid.shape)
        sys_ = self._system_cache.get(key)
        if sys_ is None:
            sys_ = BAFRSSystem(self.human, grid, self.delta, self.gamma, self.n_headings, self.intrinsic)
            if len(self._system_cache) > 8:
                self._system_cache.clear()
            self._system_cache[key] = sys_
        return sys_

    def initial_values(self, grid: Grid, position, belief) -> np.ndarray:
        """The initial values of a prediction: negative inside the initial set.

        Parameters
        ----------
        grid : Grid
            The prediction's grid (from `grid_for`).
        position : array_like, shape (2,)
            Measured position, m.
        belief : numpy.ndarray, shape (K,)
            Current belief over the hypotheses.

        Returns
        -------
        numpy.ndarray
            Array of the grid's shape: max(signed distance to the disk of radius r0 (m), signed distance to the
            belief box scaled by `belief_scale`).
        """
        disk = grid.ball(position, self.r0, dims=(0, 1))
        if self.K == 1:
            return disk
        scale = self.belief_scale
        if scale is None:
            scale = float(min(grid.spacing[:2]) / grid.spacing[2])
        # the belief box [b - w, b + w] (within [0, 1]) grown by half a belief cell on each side, at least two
        # cells wide: every node of the box is then at least half a cell inside. An edge on a node (a belief at an
        # axis end, or w a multiple of the spacing) leaves a set of zero thickness along the belief axis that the
        # dissipation erodes: with belief (0, 1) and 5 or 11 belief cells the set grew at 0.9 of the person's speed.
        # A larger initial set only adds reachable states (monotonicity), so the set stays an over-approximation.
        sp = grid.spacing[2]
        lo = np.clip(belief[:-1] - self.belief_halfwidth, 0.0, 1.0) - 0.5 * sp
        hi = np.clip(belief[:-1] + self.belief_halfwidth, 0.0, 1.0) + 0.5 * sp
        hi = np.maximum(hi, lo + 2.0 * sp)
        box = grid.box(lo, hi, dims=tuple(range(2, grid.ndim))) * scale
        return np.maximum(disk, box)

    def solve(self, position, belief, times):
        """The joint-space solution over (x, y, P_1..P_{K-1}).

        Parameters
        ----------
        position : array_like, shape (2,)
            Measured position (x, y), m.
        belief : array_like, shape (K,)
            Current belief (non-negative, summing to 1).
        times : array_like, shape (T,)
            Absolute prediction times, s, strictly increasing, T >= 2; times[0] is the time of the measurement.

        Returns
        -------
        Solution
            Values of shape (T, *grid.shape) on the relative times times - times[0]; also kept in
            `last_solution` (and timings in `last_timing`).

        Raises
        ------
        ModelError
            When the position, belief or times are malformed.
        GridError
            When the position lies outside a fixed grid or the arrays would exceed the memory limit.
        """
        x = _check_position(position)
        b = validate_belief_vector(belief, self.K)
        t = _check_times(times)
        t0 = _time.perf_counter()
        horizon = t[-1] - t[0]
        if self.grid is None:  # the window's size, checked before it is built
            n_xy = (2 * (self.r0 + float(self.human.speed) * horizon + window_pad(self.pad, self.cell)) / self.cell
                    + 3) ** 2
            check_memory(8.0 * n_xy * self.belief_cells ** (self.K - 1),
                         f"the window of a {horizon:g} s BA-FRS prediction (one float64 array)")
        grid = self.grid_for(x, horizon)
        # the solver's arrays, and the per-(x, y) heading likelihood tables (float64 and float32, twice each)
        check_memory(solve_bytes(grid, len(t)) + 24.0 * grid.shape[0] * grid.shape[1] * self.K * self.n_headings,
                     f"a BA-FRS prediction over {horizon:g} s on {grid}")
        system = self.system_for(grid)
        t1 = _time.perf_counter()
        sol = solve(system, grid, self.initial_values(grid, x, b), t - t[0], self.settings)
        t2 = _time.perf_counter()
        self.last_timing = {"setup": t1 - t0, "solve": t2 - t1, **{k: v for k, v in sol.stats.items()}}
        self.last_solution = sol
        return sol

    def predict(self, position, belief, times) -> Occupancy:
        """Where the person can be at each time under δ-likely headings.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position (x, y) measured at times[0], m.
        belief : array_like, shape (K,)
            Current belief over the K hypotheses (non-negative, summing to 1).
        times : array_like, shape (T,)
            Absolute times, s, strictly increasing, T >= 2; times[0] is the time of the measurement.

        Returns
        -------
        Occupancy
            One (x, y) polygon set (m) per time, never empty, containing the disk of radius r0 at times[0].

        Raises
        ------
        ModelError
            When the position, belief or times are malformed.
        GridError
            When the position lies outside a fixed grid or the arrays would exceed the memory limit.
        TruncatedPredictionError
            With ``on_edge="raise"``, when a set reaches the edge of the grid.

        Warns
        -----
        ReachWarning
            When the BA-FRS is empty at some time and the full FRS disk is used there.
        """
        sol = self.solve(position, belief, times)
        t = _check_times(times)
        t2, c2 = _time.perf_counter(), _time.process_time()
        margin = default_margin(sol.grid, (0, 1), self.settings.mode) if self.margin is None else self.margin
        occ = Occupancy.from_values(sol.grid, t, sol.values, dims=(0, 1), margin=margin)
        # the joint solution's (x, y) projection reaching the grid's edge (the belief axes' ends are no edge)
        edge = Occupancy.first_edge_time(sol.grid, t, sol.values, dims=(0, 1))
        empty = [k for k in range(1, len(t)) if occ.sets[k].is_empty]
        if empty:
            # no state of the BA-FRS survives (e.g. no heading is δ-likely there): the person is still somewhere,
            # so those times fall back to the full FRS disk r0 + v (t - t0) plus the margin (never an empty answer)
            x = np.asarray(position, dtype=float)
            sets = list(occ.sets)
            for k in empty:
                sets[k] = circumscribed_disk(x, self.r0 + float(self.human.speed) * (t[k] - t[0]) + margin)
            occ = Occupancy(t, sets)
            warnings.warn(f"BA-FRS empty at {len(empty)} of {len(t) - 1} prediction times (no δ-likely heading, "
                          f"δ = {self.delta}); the full FRS is used there", ReachWarning, stacklevel=2)
        if self.clip:  # the exact full FRS: removes nothing reachable
            occ = clip_to_reach(occ, _check_position(position), self.r0, float(self.human.speed))
        self.last_timing["contour"] = _time.perf_counter() - t2
        self.last_timing["cpu_contour"] = _time.process_time() - c2
        self.last_timing["empty_times_replaced"] = len(empty)
        return apply_edge_policy(occ, edge, sol.grid, self.on_edge, repr(self))

    def __repr__(self):
        return f"BAFRSPredictor({self.human!r}, delta={self.delta}, gamma={self.gamma})"
