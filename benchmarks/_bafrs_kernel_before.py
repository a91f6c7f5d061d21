"""The BA-FRS Hamiltonian kernel as it was before issue 11 (scalar heading maxima, a full index decomposition
per cell), kept verbatim so that `bench_predict.py` can time it against the current kernel in the same run.

`use_kernel_before()` swaps it into `reach.bafrs` for the duration of a `with` block; it computes the same
numbers as `reach.bafrs_system.bafrs_hamiltonian_serial` (the benchmark checks the final sets' areas agree).
"""
from __future__ import annotations

import contextlib

import numpy as np
from numba import njit, prange

import reach.bafrs_system


@njit(cache=True, inline="always")
def _cell(c, shape, start, gshape, baxes, K, P):
    """Decompose box cell c: fill P (K,) with its projected belief; return (xy flat index, grid flat index)."""
    nd = shape.shape[0]
    rem = c + 0
    s = 0.0
    g = 0
    mult = 1
    ix = 0
    iy = 0
    for d in range(nd - 1, -1, -1):
        i = rem % shape[d] + start[d]
        rem = rem // shape[d]
        g += i * mult
        mult *= gshape[d]
        if d >= 2:
            v = min(max(baxes[d - 2, i], 0.0), 1.0)
            P[d - 2] = v
            s += v
        elif d == 1:
            iy = i
        else:
            ix = i
    if s > 1.0:
        for k in range(K - 1):
            P[k] /= s
        s = 1.0
    P[K - 1] = 1.0 - s
    return ix * gshape[1] + iy, g


@njit(cache=True, inline="always")
def _cell_at(g, gshape, baxes, K, P):
    """Grid cell of flat (C-order) index g: fill P (K,) with its projected belief; return its xy flat index."""
    nd = gshape.shape[0]
    rem = g + 0
    s = 0.0
    ix = 0
    iy = 0
    for d in range(nd - 1, -1, -1):
        i = rem % gshape[d]
        rem = rem // gshape[d]
        if d >= 2:
            v = min(max(baxes[d - 2, i], 0.0), 1.0)
            P[d - 2] = v
            s += v
        elif d == 1:
            iy = i
        else:
            ix = i
    if s > 1.0:
        for k in range(K - 1):
            P[k] /= s
        s = 1.0
    P[K - 1] = 1.0 - s
    return ix * gshape[1] + iy


_CHUNK = 64


def _bafrs_hamiltonian(p, shape, start, cells, gshape, baxes, Lc, Lm, ev, delta, gamma, mix_rate, mix_ref, out):
    """H(z, p) for every cell of a box: p (ndim, ncells), shape/start (ndim,) of the box, out (ncells,);
    or, when `cells` (int64 flat grid indices) is not empty, for those cells (the narrow band).

    Lc (nxy, K, nh) likelihoods at the heading samples, Lm (nxy, K, nh) their window maxima,
    ev (2, nh) = v_eff (cos u_j, sin u_j), all float32 (eight headings per SIMD lane group).
    H = drift + the maximum over allowed headings j of v_eff p_xy . e_j + sum_k p_Pk gamma P+_k(u_j).
    """
    ncell = out.shape[0]
    nh = ev.shape[1]
    K = Lc.shape[1]
    nchunk = (ncell + _CHUNK - 1) // _CHUNK
    d32 = np.float32(delta)
    for ch in prange(nchunk):
        P = np.empty(K)
        m = np.empty(nh, dtype=np.float32)
        mm = np.empty(nh, dtype=np.float32)
        val = np.empty(nh, dtype=np.float32)
        e0 = ev[0]
        e1 = ev[1]
        for c in range(ch * _CHUNK, min(ncell, (ch + 1) * _CHUNK)):
            if cells.shape[0] > 0:
                q = _cell_at(cells[c], gshape, baxes, K, P)
            else:
                q, _g = _cell(c, shape, start, gshape, baxes, K, P)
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
                free = max(free, val[j])
                best = max(best, val[j] if mm[j] >= d32 else np.float32(-3e38))
            # no δ-likely heading at this state: nothing can be excluded, every heading is allowed
            out[c] = drift + (best if best > -3e38 else free)


bafrs_hamiltonian_before = njit(cache=True, parallel=True, fastmath=True, error_model="numpy")(_bafrs_hamiltonian)
bafrs_hamiltonian_before_serial = njit(cache=True, parallel=False, fastmath=True,
                                       error_model="numpy")(_bafrs_hamiltonian)


@contextlib.contextmanager
def use_kernel_before():
    """Within the block, `reach.bafrs_system.BAFRSSystem` evaluates H with the kernel of before issue 11."""
    saved = reach.bafrs_system.bafrs_hamiltonian, reach.bafrs_system.bafrs_hamiltonian_serial

    def one_speed(kernel):
        # the kernel of before had one speed: BAFRSSystem now also passes the band's lowest speeds (after ev),
        # empty for a single-speed model, which is what the benchmark predicts
        def call(*args):
            if args[9].shape[1] != 0:
                raise TypeError("the kernel of before has one speed; this model has a speed band")
            return kernel(*args[:9], *args[10:])
        return call

    reach.bafrs_system.bafrs_hamiltonian, reach.bafrs_system.bafrs_hamiltonian_serial = \
        one_speed(bafrs_hamiltonian_before), one_speed(bafrs_hamiltonian_before_serial)
    try:
        yield
    finally:
        reach.bafrs_system.bafrs_hamiltonian, reach.bafrs_system.bafrs_hamiltonian_serial = saved
