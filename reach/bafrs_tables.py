"""The BA-FRS Hamiltonian on a fixed set of cells, with the per-cell heading tables computed once.

Between two rebuilds of the narrow band the solver evaluates H on the same cells at every Runge-Kutta stage
(16 stages for the BA-FRS's default band), and everything about a cell's headings but the costate depends on
the cell alone: its belief P, the allowed headings (the window-maximum mixture reaches δ, or none does) and the
posterior ratios R_kj = L_k(u_j) / sum_i P_i L_i(u_j). `MixtureTables` keeps them for the current cells, so a
stage only adds v_eff p_xy . e_j + sum_k p_Pk gamma P_k R_kj and takes the maximum over the allowed headings.
When the band is rebuilt, the rows of the cells it keeps are copied from the previous tables.
Same H as `reach.bafrs_kernels.bafrs_hamiltonian` up to float32 rounding (w (L / m) instead of (w L) / m).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .bafrs_kernels import _belief_at, _next_index, run_hamiltonian, run_hamiltonian_parallel, run_tables
from .schemes import maxnum32

_CHUNK = 64  # cells per parallel task

# tables beyond this size (bytes) are not kept: the solver falls back to the kernel that recomputes them
TABLE_BYTES_MAX = 128 * 2 ** 20


def _mixture_tables(cells, match, gshape, baxes, Lc, Lm, delta, old_R, old_OK, old_PB, R, OK, PB):
    """Fill, for the flat grid indices `cells` (n,), PB (n, K) the projected beliefs, OK (n, nh) uint8 the
    allowed headings (1: allowed) and R (n, K - 1, nh) float32 the ratios L_k(u_j) / (m_j + 1e-30).

    A cell with match[c] >= 0 is row match[c] of the previous tables old_R, old_OK, old_PB: its rows are copied
    instead of recomputed (the same numbers)."""
    n = cells.shape[0]
    K = Lc.shape[1]
    nh = Lc.shape[2]
    nd = gshape.shape[0]
    nchunk = (n + _CHUNK - 1) // _CHUNK
    d32 = np.float32(delta)
    for ch in prange(nchunk):
        P = np.empty(K)
        idx = np.empty(nd, dtype=np.int64)
        m = np.empty(nh, dtype=np.float32)
        mm = np.empty(nh, dtype=np.float32)
        prev = -2
        for c in range(ch * _CHUNK, min(n, (ch + 1) * _CHUNK)):
            g = cells[c]
            o = match[c]
            if o >= 0:  # element loops: a row assignment of array views costs several times more
                for k in range(R.shape[1]):
                    for j in range(nh):
                        R[c, k, j] = old_R[o, k, j]
                for j in range(nh):
                    OK[c, j] = old_OK[o, j]
                for k in range(K):
                    PB[c, k] = old_PB[o, k]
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
            n_allowed = 0
            for j in range(nh):
                n_allowed += 1 if mm[j] >= d32 else 0
            okc = OK[c]
            # no δ-likely heading at this state: nothing can be excluded, every heading is allowed
            for j in range(nh):
                okc[j] = 1 if (mm[j] >= d32 or n_allowed == 0) else 0
            for k in range(K - 1):
                Lk = Lq[k]
                Rk = R[c, k]
                for j in range(nh):
                    Rk[j] = Lk[j] / (m[j] + np.float32(1e-30))


def _tabulated_hamiltonian(p, R, OK, PB, ev, evlo, gamma, mix_rate, mix_ref, fused, out):
    """H (n,) from the tables of `_mixture_tables` for costates p (ndim, n); ev, evlo (2, nh) float32: the top
    and lowest effective speeds times e_j (the position part is the larger of the two dot products; evlo (2, 0):
    one speed). With `fused` and one belief axis (K = 2), one pass over the headings computes each heading's
    value and the maximum (about half the time of the separate loops, the same numbers)."""
    n = out.shape[0]
    K = PB.shape[1]
    nh = ev.shape[1]
    nchunk = (n + _CHUNK - 1) // _CHUNK
    for ch in prange(nchunk):
        val = np.empty(nh, dtype=np.float32)
        e0 = ev[0]
        e1 = ev[1]
        banded = evlo.shape[1] > 0  # an empty evlo: one speed
        l0 = evlo[0]
        l1 = evlo[1]
        for c in range(ch * _CHUNK, min(n, (ch + 1) * _CHUNK)):
            px = np.float32(p[0, c])
            py = np.float32(p[1, c])
            if fused and K == 2:  # one belief axis: one pass over the headings
                pb = p[2, c]
                P0 = PB[c, 0]
                w = np.float32(pb * gamma * P0)
                R0 = R[c, 0]
                okc = OK[c]
                best = np.float32(-3e38)
                if banded:
                    for j in range(nh):
                        v = maxnum32(px * e0[j] + py * e1[j], px * l0[j] + py * l1[j]) + w * R0[j]
                        best = maxnum32(best, v if okc[j] else np.float32(-3e38))
                else:
                    for j in range(nh):
                        v = px * e0[j] + py * e1[j] + w * R0[j]
                        best = maxnum32(best, v if okc[j] else np.float32(-3e38))
                out[c] = pb * (mix_rate * (mix_ref[0] - P0) - gamma * P0) + best
                continue
            if banded:  # speeds in [v_lo, v_hi]: the larger end of the band's dot products
                for j in range(nh):
                    val[j] = maxnum32(px * e0[j] + py * e1[j], px * l0[j] + py * l1[j])
            else:
                for j in range(nh):
                    val[j] = px * e0[j] + py * e1[j]
            drift = 0.0
            for k in range(K - 1):
                pb = p[2 + k, c]
                Pk = PB[c, k]
                drift += pb * (mix_rate * (mix_ref[k] - Pk) - gamma * Pk)
                w = np.float32(pb * gamma * Pk)
                Rk = R[c, k]
                for j in range(nh):
                    val[j] += w * Rk[j]
            okc = OK[c]
            best = np.float32(-3e38)
            for j in range(nh):
                best = maxnum32(best, val[j] if okc[j] else np.float32(-3e38))
            out[c] = drift + best


def _same_cells(a, b):
    """Whether the int64 arrays a and b (n,) hold the same indices (np.array_equal without its temporaries)."""
    if a.shape[0] != b.shape[0]:
        return False
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


def _match_sorted(old, cells, match):
    """match[c] <- the position of cells[c] in old, or -1, for strictly increasing int64 arrays old and cells
    (a merge: one pass over both); returns how many were found."""
    i = 0
    found = 0
    for c in range(cells.shape[0]):
        g = cells[c]
        while i < old.shape[0] and old[i] < g:
            i += 1
        if i < old.shape[0] and old[i] == g:
            match[c] = i
            found += 1
        else:
            match[c] = -1
    return found


def _increasing(a):
    """Whether the int64 array a is strictly increasing."""
    for i in range(1, a.shape[0]):
        if a[i] <= a[i - 1]:
            return False
    return True


_OPTIONS = {"cache": True, "fastmath": True, "error_model": "numpy"}
same_cells = njit(cache=True)(_same_cells)
match_sorted = njit(cache=True)(_match_sorted)
increasing = njit(cache=True)(_increasing)
mixture_tables = njit(parallel=False, **_OPTIONS)(_mixture_tables)
mixture_tables_parallel = njit(parallel=True, **_OPTIONS)(_mixture_tables)
tabulated_hamiltonian = njit(parallel=False, **_OPTIONS)(_tabulated_hamiltonian)
tabulated_hamiltonian_parallel = njit(parallel=True, **_OPTIONS)(_tabulated_hamiltonian)


class MixtureTables:
    """The heading tables of the cells of the last call, rebuilt when the cells change.

    A rebuild of the narrow band keeps most of its cells (the front moves by a few cells between rebuilds), so a
    rebuild of the tables copies the rows of the cells it already has and computes only the new ones
    (`incremental`; `copied` counts the rows copied at the last rebuild). With one belief axis the Hamiltonian
    takes one pass over the headings per cell (`fused`), from tables of the allowed headings' ratios only, as runs
    of consecutive headings (`runs`, `reach.bafrs_tables.RunTables`: the same numbers bit for bit as the masked tables
    of every heading). These are on by default and change only the time taken:
    switched off, every row is recomputed at a rebuild and the maximum takes the separate loops of the general
    case (the same numbers up to float32 rounding). The rows kept are found by a merge of the two sorted cell
    lists (`merge`; NumPy's searchsorted otherwise, or for unsorted cells), and a rebuild writes into the one of
    two kept buffer sets that does not hold the current tables (`reuse_buffers`; each up to 1.5 times the
    largest band, so up to three times the memory of one set of tables is kept between solves).

    Parameters
    ----------
    system : BAFRSSystem
        The system whose likelihood tables, δ and belief axes the tables are computed from.
    """

    def __init__(self, system):
        self.system = system
        self.cells = None
        self.builds = 0
        #: copy the rows of the cells already in the tables at a rebuild (False: recompute every row)
        self.incremental = True
        #: one pass over the headings per cell with one belief axis (False: the separate loops of the general case)
        self.fused = True
        #: with one belief axis and `fused`, keep only the allowed headings' ratios, as runs (`RunTables`;
        #: False: every heading's and the mask, as before; the same numbers, bit for bit)
        self.runs = True
        self._runs = None  # the RunTables, made on first use
        self._built_runs = False  # whether the current tables are run tables
        self.copied = 0
        #: match sorted cell lists by a merge (False: NumPy's searchsorted, as before; the same rows)
        self.merge = True
        #: write rebuilt tables into two kept buffer sets in turn (False: fresh arrays at every rebuild, as before)
        self.reuse_buffers = True
        self._spare = [None, None]  # the two buffer sets of `_buffers`
        self._side = self._next_side = 0  # the buffer set holding the current tables; the one being written

    @staticmethod
    def fits(system, n_cells: int) -> bool:
        """Whether the tables of `n_cells` cells stay within `TABLE_BYTES_MAX`."""
        nh, K = system.ev.shape[1], system.K
        return n_cells * (4 * nh * max(K - 1, 1) + nh + 8 * K) <= TABLE_BYTES_MAX

    def hamiltonian(self, cells, p, parallel: bool) -> np.ndarray:
        """H (n,) at flat grid indices `cells` (n,) int64 for costates p (ndim, n), float64.

        The tables are rebuilt when the cells differ from the last call's; with `incremental` (the default) the
        rows of the cells that were already there are copied, the others computed."""
        s = self.system
        n = len(cells)
        use_runs = self.runs and self.fused and s.K == 2
        if self.cells is None or not same_cells(self.cells, cells) or use_runs != self._built_runs:
            if use_runs != self._built_runs:  # the other kind of tables: nothing to copy from
                self.cells = None
            match = self._match(cells)
            if use_runs:
                if self._runs is None:
                    self._runs = RunTables(s)
                self._runs.build(cells, match)
                self._built_runs = True
                self.cells = cells.copy()
                self.builds += 1
                return self._runs.hamiltonian(p, parallel)
            self._built_runs = False
            nh, K = s.ev.shape[1], s.K
            R, OK, PB = self._buffers(n, max(K - 1, 1), nh, K)
            old = (self.R, self.OK, self.PB) if self.cells is not None else (R[:0], OK[:0], PB[:0])
            build = mixture_tables_parallel if parallel else mixture_tables
            build(cells, match, s.shape_arr, s.baxes, s.Lc32, s.Lm32, s.delta, *old, R, OK, PB)
            self.R, self.OK, self.PB = R, OK, PB
            self._side = self._next_side  # only a completed build moves to the other set
            self.cells = cells.copy()
            self.builds += 1
        if use_runs:
            return self._runs.hamiltonian(p, parallel)
        out = np.empty(n)
        kernel = tabulated_hamiltonian_parallel if parallel else tabulated_hamiltonian
        kernel(p, self.R, self.OK, self.PB, s.ev32, s.evlo32, s.gamma, s.mix_rate, s.mix_ref, self.fused, out)
        return out

    def _buffers(self, n, kr, nh, K):
        """Tables (R (n, kr, nh) float32, OK (n, nh) uint8, PB (n, K)) for n cells: views of the one of two kept
        buffer sets that does not hold the current tables (with `incremental`; grown by half when too small), so
        a rebuild writes into memory already mapped instead of fresh arrays; new arrays without `incremental` or
        `reuse_buffers`."""
        if not (self.incremental and self.reuse_buffers):
            self._next_side = self._side
            return (np.empty((n, kr, nh), dtype=np.float32), np.empty((n, nh), dtype=np.uint8), np.empty((n, K)))
        side = 1 - self._side
        buf = self._spare[side]
        if buf is None or buf[0].shape[0] < n or buf[0].shape[1:] != (kr, nh) or buf[2].shape[1] != K:
            m = max(n + n // 2, 64)
            buf = (np.empty((m, kr, nh), dtype=np.float32), np.empty((m, nh), dtype=np.uint8), np.empty((m, K)))
            self._spare[side] = buf
        self._next_side = side
        return buf[0][:n], buf[1][:n], buf[2][:n]

    def _match(self, cells) -> np.ndarray:
        """For each of `cells`, its row in the current tables, or -1 (every row -1 without `incremental`)."""
        old = self.cells
        if not self.incremental or old is None or len(old) == 0 or len(cells) == 0:
            self.copied = 0
            return np.full(len(cells), -1, dtype=np.int64)
        if self.merge and increasing(old) and increasing(cells):  # the band's cells: a merge of two sorted lists
            match = np.empty(len(cells), dtype=np.int64)
            self.copied = int(match_sorted(old, cells, match))
            return match
        match = np.full(len(cells), -1, dtype=np.int64)
        sorter = None if np.all(old[1:] > old[:-1]) else np.argsort(old, kind="stable")
        pos = np.minimum(np.searchsorted(old, cells, sorter=sorter), len(old) - 1)
        if sorter is not None:
            pos = sorter[pos]
        hit = old[pos] == cells
        match[hit] = pos[hit]
        self.copied = int(np.count_nonzero(hit))
        return match


class RunTables:
    """The run tables of the cells of the last build, for a `reach.bafrs_system.BAFRSSystem` with one belief axis:
    only the allowed headings' ratios, as runs of consecutive headings (the layout is in `reach.bafrs_kernels`).

    A band's tables do not fit in the core's cache, and reading them is most of the Hamiltonian's time: a cell of
    these tables reads about half the bytes of the masked tables of every heading (`MixtureTables.runs = False`),
    and its loop needs no mask. The maximum is over the same float32 values, so H is the same, bit for bit.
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
