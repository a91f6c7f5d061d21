"""The narrow band of the level-set solver: only the cells within a few cells of the zero level set are updated.

The band is the set of cells within `width` cells (Chebyshev distance in index space, any dimension) of an
interface cell, a cell whose sign of V differs from that of a neighbour along some axis. It is rebuilt from the
current values every few steps (`reach.Settings.band_rebuild`), as in the narrow-band level-set method
(Adalsteinsson and Sethian 1995): between two rebuilds the front moves by less than a cell per step, so it
stays well inside the band, and the cells outside keep their last values, except, with
`Settings(band_edges="extrapolate")` (the solver's default), the GHOST cells beyond each end of the band along
each axis (the cells its stencils read), which are refreshed by sign-preserving linear extrapolation at every
stage (`extrapolate_band_edges`), its slope limited to `BAND_SLOPE_RATIO` times the step inside the band: an end
where values come in from outside the band (an inflow end) would otherwise feed on its own step and grow
exponentially, as the grid's ghost layers did (`reach.schemes.GHOST_SLOPE_RATIO`). The extrapolation suits
values that grow like a distance away from the front;
along the BA-FRS's belief axes they do not, and there frozen edges ("freeze") follow the full grid closer
(docs/guide/bafrs_numerics.md). A forward or backward reachable set has a Hamiltonian
homogeneous of degree one in p, so V is constant along the characteristics and a value away from the front
never reaches it in the exact equation; the scheme's stencils and dissipation carry information a few cells per
step, which is why the band is a few cells wider than the stencil (measured against the full grid in
tests/test_narrowband.py and the solver guide).

The band is stored as runs ("segments") of consecutive cells along the last, contiguous axis: segment s starts at
flat index `seg_base[s]` of the padded value array, holds `seg_len[s]` cells, and its cells are entries
`seg_off[s] .. seg_off[s] + seg_len[s]` of the compact work arrays (costates, dissipation, Hamiltonian).
`cells` holds the flat (unpadded, C-order) grid index of every band cell, for the systems' Hamiltonians.
The kernels reuse the one-run bodies of `reach.schemes`, so every scheme and dimension is compiled once.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .schemes import GHOST, GHOST_SLOPE_RATIO, lf_row, rk_row

_SERIAL = {"cache": True, "error_model": "numpy"}
_PARALLEL = {"cache": True, "error_model": "numpy", "parallel": True}

#: the slope beyond a band's end along an extrapolated axis is at most this times the step next to the end's
#: (`extrapolate_band_edges`), as at the grid's edges (`reach.schemes.GHOST_SLOPE_RATIO`): an inflow end's own step
#: cannot feed back on itself. ``math.inf`` gives the unlimited slope |e - f| of before (for comparisons only).
BAND_SLOPE_RATIO = GHOST_SLOPE_RATIO
#: around an interface of {V <= level} (`build_band`) the band's half-width is this many cells less than around
#: the zero level set's (at least GHOST + 1)
LEVEL_WIDTH_LESS = 2


@njit(**_SERIAL)
def build_band(V, strides, lo, bshape, gshape, periodic, widths, level, mark, line, seg_base, seg_len, seg_off,
               cells):
    """Find the band inside the box (lo, bshape) of the padded flat values V; return (n_segments, n_cells).

    The band's cells are those within `widths` of an interface of {V <= 0}, or within `widths` less
    `LEVEL_WIDTH_LESS` (at least GHOST + 1) of an interface of {V <= level} (level >= 0, units of V; 0: only the
    former): a part of the set thinner than a cell, whose nodes all have 0 < V <= level, stays in the band
    (`reach.solver.BOX_LEVEL_CELLS`), and the few cells of small positive V just outside an ordinary front do
    not widen its band.

    strides (ndim,): strides of the padded array in elements; gshape (ndim,): the unpadded grid shape;
    periodic (ndim,) bool: axes that wrap (the box spans them whole); widths (ndim,) int64: the band's half-width
    along each axis, in cells;
    mark, line (uint8, >= box cells) and the int64 arrays seg_base, seg_len, seg_off, cells (>= box cells):
    work arrays, filled with the segments and the band's grid indices. The box is handled as a C-order block:
    along axis d, a line is `n = bshape[d]` slabs of `L = prod(bshape[d+1:])` contiguous cells, so every loop
    below runs over contiguous memory without a division per cell.
    """
    nd = bshape.shape[0]
    nbox = 1
    for d in range(nd):
        nbox *= bshape[d]
    nin = bshape[nd - 1]
    nrow = nbox // nin
    gstr = np.empty(nd, dtype=np.int64)
    gacc = 1
    for d in range(nd - 1, -1, -1):
        gstr[d] = gacc
        gacc *= gshape[d]
    rbase = np.empty(nrow, dtype=np.int64)  # padded flat index of each box row's first cell
    gbase = np.empty(nrow, dtype=np.int64)  # its grid flat index
    for r in range(nrow):
        rem = r
        pb = lo[nd - 1] + GHOST
        gb = lo[nd - 1]
        for d in range(nd - 2, -1, -1):
            i = rem % bshape[d]
            rem = rem // bshape[d]
            pb += (lo[d] + GHOST + i) * strides[d]
            gb += (lo[d] + i) * gstr[d]
        rbase[r] = pb
        gbase[r] = gb
    # line <- 2 where V <= 0, 1 where 0 < V <= level, 0 elsewhere; mark <- 2 at both cells of every neighbour pair
    # across the zero level (a sign change of V), 1 at those of the other pairs of different lines (of V - level)
    for r in range(nrow):
        pb = rbase[r]
        o = r * nin
        for j in range(nin):
            v = V[pb + j]
            line[o + j] = (1 if v <= 0.0 else 0) + (1 if v <= level else 0)
    for c in range(nbox):
        mark[c] = 0
    L = nbox
    for d in range(nd):
        n = bshape[d]
        L //= n
        wrap = periodic[d] and n == gshape[d]
        nout = nbox // (n * L)
        for ob in range(nout):
            o = ob * n * L
            for i in range(n if wrap else n - 1):
                a = o + i * L
                b = o + ((i + 1) % n) * L
                for j in range(L):
                    la = line[a + j]
                    lb = line[b + j]
                    if la != lb:
                        kind = 2 if (la == 2) != (lb == 2) else 1
                        mark[a + j] = max(mark[a + j], kind)
                        mark[b + j] = max(mark[b + j], kind)
    # dilate by widths[d] along each axis d in turn (a Chebyshev ball is the product of intervals): a cell is in
    # (2) when a cell marked 2 is at most `width` slabs before or after it, else (1) when a marked cell is at most
    # `width1`; line holds the result of the axis, and the kinds carry over to the next axis
    L = nbox
    for d in range(nd):
        n = bshape[d]
        L //= n
        wrap = periodic[d] and n == gshape[d]
        nout = nbox // (n * L)
        width = widths[d]
        width1 = min(width, max(width - LEVEL_WIDTH_LESS, GHOST + 1))
        last = np.empty(L, dtype=np.int64)
        last1 = np.empty(L, dtype=np.int64)
        for ob in range(nout):
            o = ob * n * L
            for j in range(L):
                last[j] = -(1 << 40)
                last1[j] = -(1 << 40)
            for i in range(-n if wrap else 0, n):  # forward: the nearest marked slab at or before i
                a = o + (i % n) * L
                for j in range(L):
                    if mark[a + j] == 2:
                        last[j] = i
                    if mark[a + j] >= 1:
                        last1[j] = i
                if i >= 0:
                    for j in range(L):
                        line[a + j] = 2 if i - last[j] <= width else (1 if i - last1[j] <= width1 else 0)
            for j in range(L):
                last[j] = 1 << 40
                last1[j] = 1 << 40
            for i in range(2 * n - 1 if wrap else n - 1, -1, -1):  # backward: at or after i
                a = o + (i % n) * L
                for j in range(L):
                    if mark[a + j] == 2:
                        last[j] = i
                    if mark[a + j] >= 1:
                        last1[j] = i
                if i < n:
                    for j in range(L):
                        if last[j] - i <= width:
                            line[a + j] = 2
                        elif last1[j] - i <= width1 and line[a + j] == 0:
                            line[a + j] = 1
        for c in range(nbox):
            mark[c] = line[c]
    for c in range(nbox):  # 1 for every cell of the band (`band_edge_list` reads it)
        mark[c] = 1 if mark[c] > 0 else 0
    # runs along the last axis
    ns = 0
    nc = 0
    for r in range(nrow):
        c0 = r * nin
        j = 0
        while j < nin:
            if mark[c0 + j] == 0:
                j += 1
                continue
            j0 = j
            while j < nin and mark[c0 + j] == 1:
                cells[nc + j - j0] = gbase[r] + j
                j += 1
            seg_base[ns] = rbase[r] + j0
            seg_len[ns] = j - j0
            seg_off[ns] = nc
            nc += j - j0
            ns += 1
    return ns, nc


@njit(**_SERIAL)
def band_edge_list(strides, lo, bshape, gshape, periodic, mark, axes, end, inner, inner2, step, count):
    """The ends of the band's runs along the axes `axes`, and the cells beyond them that its stencils read.

    Along each axis d with axes[d], where a run of band cells ends (or starts), edge r gets: end[r] the padded
    flat index of the run's end cell, inner[r] that of its neighbour inside the run (the end cell itself for a
    run of one cell), inner2[r] that of the next cell inside (-1 for a run of fewer than three cells),
    step[r] = +strides[d] or -strides[d] (outward) and count[r] the number of cells beyond the
    end to refresh: up to GHOST, fewer where another band cell or the padded array's end comes first. The order
    is that in which `extrapolate_band_edges` must apply them (a cell between two close runs takes the later
    value). mark (uint8, box cells, C order): 1 for the band's cells (as left by `build_band`). Returns the
    number of edges (the arrays need at most 2 ndim n_cells entries).
    """
    nd = bshape.shape[0]
    nbox = 1
    for d in range(nd):
        nbox *= bshape[d]
    ne = 0
    L = nbox
    for d in range(nd):
        n = bshape[d]
        L //= n
        s = strides[d]
        wrap = periodic[d] and n == gshape[d]
        nout = nbox // (n * L)
        if not axes[d]:
            continue
        for ob in range(nout):
            for j in range(L):
                c0 = ob * n * L + j
                # padded flat index of the line's first cell
                p0 = 0
                rem = c0
                for e in range(nd - 1, -1, -1):
                    i = rem % bshape[e]
                    rem = rem // bshape[e]
                    p0 += (lo[e] + GHOST + i) * strides[e]
                for i in range(n):
                    if mark[c0 + i * L] == 0:
                        continue
                    after = i + 1 < n and mark[c0 + (i + 1) * L] == 1
                    before = i > 0 and mark[c0 + (i - 1) * L] == 1
                    if not after:  # the run ends at i: extrapolate forward
                        k = 0
                        while k < GHOST:
                            ii = i + k + 1
                            if ii < n:
                                if mark[c0 + ii * L] == 1:
                                    break
                            elif wrap or lo[d] + ii >= gshape[d] + GHOST:
                                break
                            k += 1
                        if k > 0:
                            end[ne] = p0 + i * s
                            inner[ne] = p0 + (i - 1) * s if before else p0 + i * s
                            inner2[ne] = p0 + (i - 2) * s if before and i > 1 and mark[c0 + (i - 2) * L] == 1 \
                                else -1
                            step[ne] = s
                            count[ne] = k
                            ne += 1
                    if not before:  # the run starts at i: extrapolate backward
                        k = 0
                        while k < GHOST:
                            ii = i - k - 1
                            if ii >= 0:
                                if mark[c0 + ii * L] == 1:
                                    break
                            elif wrap or lo[d] + ii < -GHOST:
                                break
                            k += 1
                        if k > 0:
                            end[ne] = p0 + i * s
                            inner[ne] = p0 + (i + 1) * s if after else p0 + i * s
                            inner2[ne] = p0 + (i + 2) * s if after and i + 2 < n and mark[c0 + (i + 2) * L] == 1 \
                                else -1
                            step[ne] = -s
                            count[ne] = k
                            ne += 1
    return ne


@njit(**_SERIAL)
def extrapolate_band_edges(V, end, inner, inner2, step, count, ratio):
    """Overwrite the cells beyond the band's ends (the edges of `band_edge_list`) by linear extrapolation.

    Beyond each end, cell k = 1..count gets e + k slope, e the end cell's value and slope = copysign(m, e) with
    m = min(|e - f|, ratio |f - g|), f and g the next two cells inside the band (m = |e - f| where the run has
    fewer than three cells): the boundary condition of the grid's edges (`reach.schemes.fill_ghosts_axis`), which
    never makes a zero crossing. Without it the stencils would read values frozen since the band left them, whose
    growing jump to the band's values leaks into the band through the dissipation. The limit (`BAND_SLOPE_RATIO`)
    matters at an end where values come in from outside the band: there the end's value is set by the cells
    beyond it, so a slope taken from its own step grows with itself, and its kink moves the front inside the
    band. A distance-like line, whose steps change by less than `ratio` at the end, is extrapolated with the
    end's own step. Only cells outside the band are written, and in the list's order.

    V: padded values, flat (in place); end, inner, inner2, step, count (n_edges,) int64 from `band_edge_list`;
    ratio: the limit (inf: the end's own step).
    """
    for r in range(end.shape[0]):
        e0 = V[end[r]]
        f0 = V[inner[r]]
        m = abs(e0 - f0)
        if inner2[r] >= 0 and ratio < np.inf:
            m = min(m, ratio * abs(f0 - V[inner2[r]]))
        slope = m if e0 >= 0.0 else -m
        b = end[r]
        s = step[r]
        for k in range(1, count[r] + 1):
            V[b + k * s] = e0 + k * slope


@njit(cache=True, inline="always", error_model="numpy")
def _band_lf_terms(V, strides, seg_base, seg_len, seg_off, inv_dx, scheme, sign, active, alpha_c, alpha_row,
                   alpha_f, p, diss):
    for s in prange(seg_base.shape[0]):
        lf_row(V, strides, seg_base[s], seg_off[s], seg_len[s], inv_dx, scheme, sign, active, alpha_c, alpha_row,
               alpha_f, p, diss)


@njit(cache=True, inline="always", error_model="numpy")
def _band_rk_update(V, seg_base, seg_len, seg_off, u0, h, diss, dt, a, tube):
    for s in prange(seg_base.shape[0]):
        rk_row(V, seg_base[s], seg_off[s], seg_len[s], u0, h, diss, dt, a, tube)


@njit(cache=True, inline="always", error_model="numpy")
def _band_gather(V, seg_base, seg_len, seg_off, out):
    for s in prange(seg_base.shape[0]):
        b, o, n = seg_base[s], seg_off[s], seg_len[s]
        out[o:o + n] = V[b:b + n]


@njit(**_SERIAL)
def band_lf_terms(V, strides, seg_base, seg_len, seg_off, inv_dx, scheme, sign, active, alpha_c, alpha_row,
                  alpha_f, p, diss):
    """`reach.schemes.lf_terms` on the band's segments: p (ndim, ncells), diss (ncells,)."""
    _band_lf_terms(V, strides, seg_base, seg_len, seg_off, inv_dx, scheme, sign, active, alpha_c, alpha_row,
                   alpha_f, p, diss)


@njit(**_PARALLEL)
def band_lf_terms_parallel(V, strides, seg_base, seg_len, seg_off, inv_dx, scheme, sign, active, alpha_c,
                           alpha_row, alpha_f, p, diss):
    _band_lf_terms(V, strides, seg_base, seg_len, seg_off, inv_dx, scheme, sign, active, alpha_c, alpha_row,
                   alpha_f, p, diss)


@njit(**_SERIAL)
def band_rk_update(V, seg_base, seg_len, seg_off, u0, h, diss, dt, a, tube):
    """`reach.schemes.rk_update` on the band's segments (in place)."""
    _band_rk_update(V, seg_base, seg_len, seg_off, u0, h, diss, dt, a, tube)


@njit(**_PARALLEL)
def band_rk_update_parallel(V, seg_base, seg_len, seg_off, u0, h, diss, dt, a, tube):
    _band_rk_update(V, seg_base, seg_len, seg_off, u0, h, diss, dt, a, tube)


@njit(**_SERIAL)
def band_gather(V, seg_base, seg_len, seg_off, out):
    """out (ncells,) <- the band's values."""
    _band_gather(V, seg_base, seg_len, seg_off, out)


@njit(**_PARALLEL)
def band_gather_parallel(V, seg_base, seg_len, seg_off, out):
    _band_gather(V, seg_base, seg_len, seg_off, out)


@njit(**_SERIAL)
def band_max(F, seg_base, seg_len):
    """Max of a field F (flat, padded layout) over the band's cells (-inf for an empty band)."""
    m = -np.inf
    for s in range(seg_base.shape[0]):
        b = seg_base[s]
        for j in range(seg_len[s]):
            m = max(m, F[b + j])
    return m


@njit(**_SERIAL)
def band_min(F, seg_base, seg_len):
    """Min of a field F (flat, padded layout) over the band's cells (inf for an empty band)."""
    m = np.inf
    for s in range(seg_base.shape[0]):
        b = seg_base[s]
        for j in range(seg_len[s]):
            m = min(m, F[b + j])
    return m


class Band:
    """The current narrow band of one solve: its segments, its cells' grid indices and its work arrays."""

    def __init__(self, grid_shape, periodic, width):
        self.gshape = np.array(grid_shape, dtype=np.int64)
        self.periodic = np.array(periodic, dtype=np.bool_)
        self.widths = np.broadcast_to(np.asarray(width, dtype=np.int64), self.gshape.shape).copy()
        self.width = int(self.widths.min())
        n = int(np.prod(grid_shape))
        self.mark = np.zeros(n, dtype=np.uint8)
        self.line = np.zeros(n, dtype=np.uint8)
        self._base = np.zeros(n, dtype=np.int64)
        self._len = np.zeros(n, dtype=np.int64)
        self._off = np.zeros(n, dtype=np.int64)
        self._cells = np.zeros(n, dtype=np.int64)
        self.n_cells = 0
        self.rebuilds = 0
        self._edges = None

    def rebuild(self, Vf, strides, lo, bshape, level=0.0):
        """Recompute the band inside the box (lo, bshape) from the padded flat values Vf: the cells near an
        interface of {V <= 0} or of {V <= level} (`build_band`; level in units of V)."""
        ns, nc = build_band(Vf, strides, lo, bshape, self.gshape, self.periodic, self.widths, float(level), self.mark,
                            self.line, self._base, self._len, self._off, self._cells)
        self.seg_base, self.seg_len, self.seg_off = self._base[:ns], self._len[:ns], self._off[:ns]
        self.cells = self._cells[:nc]
        self.lo, self.bshape = lo.copy(), bshape.copy()  # the box that `mark` is laid out on
        self.n_cells = int(nc)
        self.rebuilds += 1
        self._edges = None

    def extrapolate(self, Vf, strides, axes):
        """Refresh the cells beyond the band's ends along `axes` (ndim,) bool that its stencils read
        (`extrapolate_band_edges` with the slope limit `BAND_SLOPE_RATIO`, read at each call; the list of ends is
        made once per rebuild, `band_edge_list`)."""
        if self._edges is None or not np.array_equal(self._edge_axes, axes):
            nbox = int(np.prod(self.bshape))
            m = 2 * len(self.gshape) * max(int(np.count_nonzero(self.mark[:nbox])), 1)  # two ends per cell and axis
            end, inner, inner2, step, count = (np.empty(m, dtype=np.int64) for _ in range(5))
            ne = band_edge_list(strides, self.lo, self.bshape, self.gshape, self.periodic, self.mark, axes, end,
                                inner, inner2, step, count)
            self._edges = (end[:ne], inner[:ne], inner2[:ne], step[:ne], count[:ne])
            self._edge_axes = np.array(axes, dtype=np.bool_)
        extrapolate_band_edges(Vf, *self._edges, float(BAND_SLOPE_RATIO))

    def kernels(self, parallel: bool):
        """(lf_terms, rk_update, gather) on the band, serial or parallel."""
        if parallel:
            return band_lf_terms_parallel, band_rk_update_parallel, band_gather_parallel
        return band_lf_terms, band_rk_update, band_gather
