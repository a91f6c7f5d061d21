"""The BA-FRS Hamiltonian and dissipation kernels (Numba, float32 heading loops), for `reach.bafrs_system`.

H(z, p) = drift + the maximum over the allowed heading samples j and speeds s in [v_lo, v_hi] of
s p_xy . e_j + sum_k p_Pk gamma P+_k(u_j), evaluated on a box of cells or on a list of cells (the narrow band).
The heading loops are written so that LLVM vectorises them (`reach.schemes.maxnum32` for the maxima, index and
belief arithmetic inline).

With one belief axis the band's heading tables can hold only the allowed headings' ratios, as runs of
consecutive headings (`run_tables`, `run_hamiltonian`; the tables' class is `reach.bafrs_tables.RunTables`).
Layout, for n cells: PB (n, 2) the projected beliefs; cell c's runs are runs RP[c] .. RP[c + 1] - 1; run r starts
at heading RS[r] (0 <= RS[r] < nh, and RS[r] + RL[r] <= 2 nh: a run may wrap round from the last heading to the
first, read from heading tables laid out twice), holds RL[r] headings, whose ratios
R_j = L_1(u_j) / sum_k P_k L_k(u_j) are RC[RO[r] .. RO[r] + RL[r]] (float32).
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
            _next_index(g, prev, gshape, idx)
            prev = g
            q = _belief_at(idx, gshape, baxes, K, P)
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


# -- the run tables of one belief axis ------------------------------------------------------------------
_U0, _U1 = np.uint64(0), np.uint64(1)


def _run_tables(cells, match, gshape, baxes, Lc, Lm, delta, old_PB, old_RP, old_RS, old_RL, old_RO, old_RC,
                PB, RP, RS, RL, RO, RC):
    """Fill the run tables (the layout in the module docstring) of the flat grid indices `cells` (n,); returns the number of runs,
    or -1 when RS, RL, RO (the runs' capacity) are too short (nothing is then valid; call again with longer ones).

    A cell with match[c] >= 0 is cell match[c] of the previous tables old_*: its rows are copied. Otherwise its
    belief, allowed headings (the window-maximum mixture reaches δ, or none does: then every heading) and ratios
    are computed as `reach.bafrs_tables._mixture_tables` does (the same float32 numbers). RC needs n nh entries."""
    n = cells.shape[0]
    K = Lc.shape[1]
    nh = Lc.shape[2]
    nd = gshape.shape[0]
    cap = RS.shape[0]
    d32 = np.float32(delta)
    P = np.empty(K)
    idx = np.empty(nd, dtype=np.int64)
    m = np.empty(nh, dtype=np.float32)
    mm = np.empty(nh, dtype=np.float32)
    rr = np.empty(2 * nh, dtype=np.float32)
    ok = np.empty(2 * nh, dtype=np.uint8)
    nr = 0  # runs so far
    nv = 0  # ratios so far
    prev = -2
    for c in range(n):
        RP[c] = nr
        g = cells[c]
        o = match[c]
        if o >= 0:
            for k in range(K):
                PB[c, k] = old_PB[o, k]
            if nr + old_RP[o + 1] - old_RP[o] > cap:
                return -1
            for r in range(old_RP[o], old_RP[o + 1]):
                RS[nr] = old_RS[r]
                RL[nr] = old_RL[r]
                RO[nr] = nv
                src = old_RO[r]
                for j in range(old_RL[r]):
                    RC[nv + j] = old_RC[src + j]
                nv += old_RL[r]
                nr += 1
            prev = -2
            continue
        _next_index(g, prev, gshape, idx)
        prev = g
        q = _belief_at(idx, gshape, baxes, K, P)
        for k in range(K):
            PB[c, k] = P[k]
        Lq = Lc[q]
        Mq = Lm[q]
        p0 = np.float32(P[0])
        L0 = Lq[0]
        M0 = Mq[0]
        for j in range(nh):  # the loops of the masked tables' build (`_mixture_tables`), so the same float32 numbers
            m[j] = p0 * L0[j]
            mm[j] = p0 * M0[j]
        for k in range(1, K):
            pk = np.float32(P[k])
            Lk = Lq[k]
            Mk = Mq[k]
            for j in range(nh):
                m[j] += pk * Lk[j]
                mm[j] += pk * Mk[j]
        n_allowed = 0
        for j in range(nh):
            n_allowed += 1 if mm[j] >= d32 else 0
        for j in range(nh):
            rr[j] = L0[j] / (m[j] + np.float32(1e-30))
        # the ratios and the allowed flags laid out twice along j: a run may go on past the last heading to the first
        for j in range(nh):
            rr[nh + j] = rr[j]
            ok[j] = 1 if mm[j] >= d32 else 0
            ok[nh + j] = ok[j]
        n_runs = 0  # run starts: an allowed heading after an excluded one (circularly), and their index sum
        start_sum = 0
        for j in range(nh):
            f = ok[nh + j] & (1 - ok[nh + j - 1])
            n_runs += f
            start_sum += j * f
        if n_runs <= 1:  # one run (the usual δ-likely cone) from start_sum, or none: every heading is allowed, or
            length = n_allowed if n_runs == 1 else nh  # none is δ-likely and then nothing can be excluded
            if nr + 1 > cap:
                return -1
            RS[nr] = start_sum
            RL[nr] = length
            RO[nr] = nv
            for t in range(length):
                RC[nv + t] = rr[start_sum + t]
            nv += length
            nr += 1
            continue
        first_excluded = 0
        while ok[first_excluded]:
            first_excluded += 1
        # walk once round the circle from the first excluded heading: every run starts after an excluded one
        # (RS + RL up to 2 nh - 1)
        j = first_excluded + 1
        end = first_excluded + nh
        while j < end:
            if not ok[j]:
                j += 1
                continue
            start = j
            while ok[j]:  # ends at the latest at `end`, an excluded heading
                j += 1
            if nr + 1 > cap:
                return -1
            length = j - start
            RS[nr] = start if start < nh else start - nh
            RL[nr] = length
            RO[nr] = nv
            for t in range(length):
                RC[nv + t] = rr[start + t]
            nv += length
            nr += 1
    RP[n] = nr
    return nr


def _run_hamiltonian(p, PB, RP, RS, RL, RO, RC, evx, evlox, gamma, mix_rate, mix_ref, out):
    """H (n,) from the run tables for costates p (3, n); evx, evlox (2, 2 nh) float32: the top and lowest
    effective speeds times e_j, laid out twice along j (evlox (2, 0): one speed). Per cell: the drift plus the
    maximum over its runs' headings of the larger of the two speeds' dot products plus w RC (float32)."""
    n = out.shape[0]
    banded = evlox.shape[1] > 0
    nchunk = (n + _CHUNK - 1) // _CHUNK
    for ch in prange(nchunk):
        for c in range(ch * _CHUNK, min(n, (ch + 1) * _CHUNK)):
            uc = np.uint64(c)
            px = np.float32(p[_U0, uc])
            py = np.float32(p[_U1, uc])
            pb = p[np.uint64(2), uc]
            P0 = PB[uc, _U0]
            w = np.float32(pb * gamma * P0)
            best = np.float32(-3e38)
            for r in range(RP[uc], RP[uc + _U1]):
                ur = np.uint64(r)
                st = np.uint64(RS[ur])
                o = np.uint64(RO[ur])
                if banded:
                    for j in range(np.uint64(RL[ur])):
                        best = maxnum32(best, maxnum32(px * evx[_U0, st + j] + py * evx[_U1, st + j],
                                                       px * evlox[_U0, st + j] + py * evlox[_U1, st + j])
                                        + w * RC[o + j])
                else:
                    for j in range(np.uint64(RL[ur])):
                        best = maxnum32(best, px * evx[_U0, st + j] + py * evx[_U1, st + j] + w * RC[o + j])
            out[uc] = pb * (mix_rate * (mix_ref[0] - P0) - gamma * P0) + best


_RUN_OPTIONS = {"cache": True, "fastmath": True, "error_model": "numpy"}
run_tables = njit(**_RUN_OPTIONS)(_run_tables)
run_hamiltonian = njit(parallel=False, **_RUN_OPTIONS)(_run_hamiltonian)
run_hamiltonian_parallel = njit(parallel=True, **_RUN_OPTIONS)(_run_hamiltonian)
