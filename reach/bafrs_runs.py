"""The BA-FRS heading tables of one belief axis stored as runs of allowed headings: `RunTables`.

With one belief axis (two hypotheses) a stage's Hamiltonian at a band cell is the maximum over the allowed
headings j of v_eff p_xy . e_j + w R_j (w = p_P gamma P, R_j = L_1(u_j) / sum_k P_k L_k(u_j)), plus the drift.
`reach.bafrs_tables.MixtureTables` keeps R for every heading and a mask of the allowed ones (360 bytes a cell
with 72 headings), and reading them is most of the kernel's time: the tables of a band do not fit in the
core's cache. Here a cell keeps only the ratios of its allowed headings, as runs of consecutive headings
(usually one: the headings within the δ-likely cone; a run may wrap round from the last heading to the first,
read from heading tables laid out twice), so a cell reads about half the bytes and its loop needs no mask.
The maximum is over the same values, so H is the same, bit for bit, as that of the masked one-pass kernel.

Layout, for n cells: PB (n, 2) the projected beliefs; cell c's runs are runs RP[c] .. RP[c + 1] - 1; run r starts
at heading RS[r] (0 <= RS[r] < nh, and RS[r] + RL[r] <= 2 nh), holds RL[r] headings, whose ratios are
RC[RO[r] .. RO[r] + RL[r]] (float32).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .schemes import maxnum32

_CHUNK = 64  # cells per parallel task
_U0, _U1 = np.uint64(0), np.uint64(1)


def _run_tables(cells, match, gshape, baxes, Lc, Lm, delta, old_PB, old_RP, old_RS, old_RL, old_RO, old_RC,
                PB, RP, RS, RL, RO, RC):
    """Fill the run tables (module docstring) of the flat grid indices `cells` (n,); returns the number of runs,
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
        for k in range(K):
            PB[c, k] = P[k]
        q = idx[0] * gshape[1] + idx[1]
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
        if n_allowed == 0 or n_allowed == nh:  # every heading allowed (none δ-likely: nothing can be excluded)
            if nr + 1 > cap:
                return -1
            RS[nr] = 0
            RL[nr] = nh
            RO[nr] = nv
            for j in range(nh):
                RC[nv + j] = rr[j]
            nv += nh
            nr += 1
            continue
        n_runs = 0  # run starts: an allowed heading after an excluded one (circularly), and their index sum
        start_sum = 0
        for j in range(nh):
            f = ok[nh + j] & (1 - ok[nh + j - 1])
            n_runs += f
            start_sum += j * f
        if n_runs == 1:  # one run (the usual δ-likely cone): it starts at start_sum and holds every allowed heading
            if nr + 1 > cap:
                return -1
            RS[nr] = start_sum
            RL[nr] = n_allowed
            RO[nr] = nv
            for t in range(n_allowed):
                RC[nv + t] = rr[start_sum + t]
            nv += n_allowed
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


_OPTIONS = {"cache": True, "fastmath": True, "error_model": "numpy"}
run_tables = njit(**_OPTIONS)(_run_tables)
run_hamiltonian = njit(parallel=False, **_OPTIONS)(_run_hamiltonian)
run_hamiltonian_parallel = njit(parallel=True, **_OPTIONS)(_run_hamiltonian)


class RunTables:
    """The run tables (module docstring) of the cells of the last build, for a `reach.bafrs_system.BAFRSSystem`
    with one belief axis.

    Two buffer sets are kept and written in turn, so that a rebuild copies the kept cells' rows from the current
    tables into memory already mapped.

    Parameters
    ----------
    system : BAFRSSystem
        The system (two hypotheses) whose likelihood tables, δ and belief axis the tables are computed from.
    """

    def __init__(self, system):
        self.system = system
        nh = system.ev.shape[1]
        self.evx = np.ascontiguousarray(np.concatenate([system.ev32, system.ev32], axis=1))
        lo = system.evlo32
        self.evlox = np.ascontiguousarray(np.concatenate([lo, lo], axis=1)) if lo.shape[1] > 0 else lo
        self.nh = nh
        #: the runs' capacity a build starts with, per cell (grown and built again when a band has more)
        self.runs_per_cell = 2.0
        self.tables = None  # (PB, RP, RS, RL, RO, RC) of the current cells
        self._spare = [None, None]
        self._side = 0
        self.regrown = 0  # builds done again with more room for the runs

    def build(self, cells, match) -> None:
        """Make the tables of the flat grid indices `cells` (n,) int64, copying the rows of cell match[c] >= 0 of the
        current tables (match (n,) int64, -1 for a cell to compute)."""
        s = self.system
        n = len(cells)
        side = 1 - self._side
        cap = max(int(self.runs_per_cell * n), 1)
        while True:
            buf = self._spare[side]
            if buf is None or buf[0].shape[0] < n or buf[2].shape[0] < cap or buf[5].shape[0] < n * self.nh:
                m = max(n + n // 2, 64)
                mr = max(cap, int(self.runs_per_cell * m))
                buf = (np.empty((m, 2)), np.empty(m + 1, dtype=np.int64), np.empty(mr, dtype=np.int64),
                       np.empty(mr, dtype=np.int64), np.empty(mr, dtype=np.int64), np.empty(m * self.nh, dtype=np.float32))
                self._spare[side] = buf
            PB, RP, RS, RL, RO, RC = buf[0][:n], buf[1][:n + 1], buf[2], buf[3], buf[4], buf[5]
            old = self.tables if self.tables is not None else (PB[:0], RP[:1] * 0, RS[:0], RL[:0], RO[:0], RC[:0])
            if self.tables is None:
                match = np.full(n, -1, dtype=np.int64)
            nr = run_tables(cells, match, s.shape_arr, s.baxes, s.Lc32, s.Lm32, s.delta, *old, PB, RP, RS, RL, RO,
                            RC)
            if nr >= 0:
                break
            cap = 2 * RS.shape[0]  # more runs than the capacity: grow the run arrays and build again
            self._spare[side] = None
            self.regrown += 1
        self.tables = (PB, RP, RS, RL, RO, RC)
        self._side = side

    def hamiltonian(self, p, parallel: bool) -> np.ndarray:
        """H (n,) at the cells of the last `build` for costates p (3, n), float64."""
        s = self.system
        PB, RP, RS, RL, RO, RC = self.tables
        out = np.empty(PB.shape[0])
        kernel = run_hamiltonian_parallel if parallel else run_hamiltonian
        kernel(p, PB, RP, RS, RL, RO, RC, self.evx, self.evlox, s.gamma, s.mix_rate, s.mix_ref, out)
        return out
