"""The BA-FRS Hamiltonian and dissipation kernels (Numba, float32 heading loops), for `reach.bafrs_system`.

H(z, p) = drift + the maximum over the allowed heading samples j and speeds s in [v_lo, v_hi] of
s p_xy . e_j + sum_k p_Pk gamma P+_k(u_j), evaluated on a box of cells or on a list of cells (the narrow band).
The heading loops are written so that LLVM vectorises them (`reach.schemes.maxnum32` for the maxima, index and
belief arithmetic inline).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .schemes import maxnum32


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
