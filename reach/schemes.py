"""Upwind one-sided derivatives (first order, ENO2, WENO5) and the fused Numba kernels of the solver.

Each scheme is written once, for one axis, in `reach.stencils` (`lf_row` applies them to one run of cells;
the names are importable from here too). The kernels below apply it along every
axis of a padded value array of any dimension: the array is handled as a flat vector with one
stride per axis, and the cells of the active box are visited row by row (a row runs along the last,
contiguous axis). So one compiled kernel serves 2-, 3- and 4-D grids, every axis and every box, and
no new grid, parameter value or number of output times ever compiles anything.

Kernels (all `cache=True`; each in a serial and a `parallel=True` version, over rows, see `Kernels`):
- `lf_terms`: for every cell of the box, p = sign (D- + D+) / 2 per axis and the Lax-Friedrichs
  dissipation 1/2 sum_i alpha_i (D+_i - D-_i), in one pass;
- `rk_update`: the TVD Runge-Kutta combination V <- a u0 + (1 - a) (V + dt (diss - H)) in place, with the
  tube-mode minimum;
- `box_gather`, `box_extent`, `box_max`: copy the box, find the extent of {V <= level}, max of a field;
  `front_step`: one cell of V across its zero level set;
- `box_copy_finite`, `box_min_finite`: an output time's values, or their minimum over the trailing axes, checked
  finite.

`maxnum32` is the float32 maximum that lets the systems' heading loops vectorise (`reach.bafrs_kernels`).
"""
import math

import numpy as np
from numba import njit, prange

from .stencils import (
    GHOST,
    ORDER,
    SCHEMES,
    SLICED_ROWS,
    WENO5_PER_CELL,
    lf_row,
    maxnum32,
)

__all__ = ["GHOST", "GHOST_SLOPE_RATIO", "ORDER", "PARALLEL", "SCHEMES", "SERIAL", "SLICED_ROWS", "WENO5_PER_CELL", "Kernels", "box_copy_finite", "box_max", "box_min_finite",
           "fill_ghosts_axis", "fill_ghosts_box", "lf_row", "lf_terms", "maxnum32", "rk_row", "rk_update"]

#: the ghost layers' slope beyond a non-periodic edge is at most this times the step next to the edge's
#: (`fill_ghosts_axis`): an inflow edge's own step cannot feed back on itself
GHOST_SLOPE_RATIO = 2.0

# -- box addressing ---------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _row_base(r, strides, lo, bshape):
    """Flat index (into the padded array) of the first cell of row r of the box."""
    nd = bshape.shape[0]
    rem = r + 0
    base = lo[nd - 1] + GHOST
    for d in range(nd - 2, -1, -1):
        i = rem % bshape[d]
        rem = rem // bshape[d]
        base += (lo[d] + GHOST + i) * strides[d]
    return base


@njit(cache=True, inline="always")
def _n_rows(bshape):
    n = 1
    for d in range(bshape.shape[0] - 1):
        n *= bshape[d]
    return n


# -- the kernels --------------------------------------------------------------------------------------


@njit(cache=True, inline="always", error_model="numpy")
def _lf_terms(V, strides, lo, bshape, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss):
    """Costates and Lax-Friedrichs dissipation on the box, in one pass over the padded values.

    V: padded values, flat; strides (ndim,) in elements; lo, bshape (ndim,): the box (unpadded indices);
    inv_dx (ndim,); scheme 0/1/2 (first, eno2, weno5); sign +1 forward, -1 backward (p is sign times the
    average of D- and D+); active (ndim,) bool: axes not differentiated (p_i = 0) where False;
    alpha_c (ndim, >= bshape[-1]) rows of constant bounds, or per-cell ones in alpha_f[alpha_row[i]]
    (flat, padded layout) where alpha_row[i] >= 0.
    Out: p (ndim, nbox), diss (nbox,) = 1/2 sum_i alpha_i (D+_i - D-_i).
    The inner loops run over slices along the contiguous axis, so that LLVM vectorises them.
    """
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    for r in prange(_n_rows(bshape)):
        base = _row_base(r, strides, lo, bshape)
        lf_row(V, strides, base, r * nin, nin, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss)


@njit(cache=True, inline="always", error_model="numpy")
def rk_row(V, base, o, nin, u0, h, diss, dt, a, tube):
    """`_rk_update` for one run of `nin` cells: padded flat index `base`, offset `o` into u0, h and diss.

    The arrays are indexed directly by uint64 indices (no views of the run, no wrap-around checks; as
    `reach.stencils._lf_row_indexed`)."""
    b = 1.0 - a
    ub = np.uint64(base)
    uo = np.uint64(o)
    if tube:
        for j in range(np.uint64(nin)):
            u = u0[uo + j]
            V[ub + j] = min(a * u + b * (V[ub + j] + dt * (diss[uo + j] - h[uo + j])), u)
    else:
        for j in range(np.uint64(nin)):
            V[ub + j] = a * u0[uo + j] + b * (V[ub + j] + dt * (diss[uo + j] - h[uo + j]))


@njit(cache=True, inline="always", error_model="numpy")
def _rk_update(V, strides, lo, bshape, u0, h, diss, dt, a, tube):
    """V <- a u0 + (1 - a) (V + dt (diss - h)) on the box (in place); with `tube`, then V <- min(V, u0)."""
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    for r in prange(_n_rows(bshape)):
        base = _row_base(r, strides, lo, bshape)
        rk_row(V, base, r * nin, nin, u0, h, diss, dt, a, tube)


@njit(cache=True, inline="always", error_model="numpy")
def _box_gather(V, strides, lo, bshape, out):
    """out (nbox,) <- the box of the padded values V."""
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    for r in prange(_n_rows(bshape)):
        base = _row_base(r, strides, lo, bshape)
        o = r * nin
        out[o:o + nin] = V[base:base + nin]


@njit(cache=True, error_model="numpy", fastmath={"reassoc"})
def box_copy_finite(V, strides, lo, bshape, out):
    """out (nbox,) <- the box of the padded values V (C order); returns whether every copied value is finite.

    One pass: v * 0 is 0 for a finite v and NaN otherwise, so the sum of them is NaN exactly when some value is
    NaN or infinite (only reassociation is allowed, which keeps that)."""
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    bad = 0.0
    for r in range(_n_rows(bshape)):
        base = _row_base(r, strides, lo, bshape)
        o = r * nin
        for j in range(nin):
            v = V[base + j]
            out[o + j] = v
            bad += v * 0.0
    return bad == 0.0


@njit(cache=True, error_model="numpy", fastmath={"reassoc"})
def box_min_finite(V, strides, lo, bshape, n_lead, out):
    """out (prod(bshape[:n_lead]),) <- the minimum of the box of the padded values V over its trailing axes
    n_lead..ndim-1, for each index of its leading axes (C order); returns whether every value of the box is finite.

    The minimum keeps the first of equal values (as `reach.occupancy_from_grid.min_over_axes`, so the same
    numbers as numpy's `min`); the finiteness check is that of `box_copy_finite`. 1 <= n_lead < ndim."""
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    per_lead = 1  # rows of the box per index of the leading axes
    for d in range(n_lead, nd - 1):
        per_lead *= bshape[d]
    bad = 0.0
    for i in range(out.shape[0]):
        m = np.inf
        for r in range(i * per_lead, (i + 1) * per_lead):
            base = np.uint64(_row_base(r, strides, lo, bshape))  # unsigned: no view of the row, no wrap-around check
            for j in range(np.uint64(nin)):  # two loops: the minimum and the check vectorise apart, not together
                m = min(m, V[base + j])
            for j in range(np.uint64(nin)):
                bad += V[base + j] * 0.0
        out[i] = m
    return bad == 0.0


@njit(cache=True, error_model="numpy")
def box_max(F, strides, lo, bshape):
    """Max of a field F (flat, padded layout) over the box."""
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    m = -np.inf
    for r in range(_n_rows(bshape)):
        base = _row_base(r, strides, lo, bshape)
        for j in range(nin):
            if F[base + j] > m:
                m = F[base + j]
    return m


@njit(cache=True, inline="always", error_model="numpy")
def _box_extent(V, strides, lo, bshape, level, ext_lo, ext_hi):
    """Index range (unpadded, per axis) of the cells of the box with V <= level: ext_lo, ext_hi inclusive.

    level >= 0, in the units of V. Returns 0 (and leaves ext_* untouched) when no cell has V <= level, 1 when
    some cell has V <= level but none V <= 0, 2 when some cell has V <= 0.
    """
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    nr = _n_rows(bshape)
    first = np.empty(nr, dtype=np.int64)
    last = np.empty(nr, dtype=np.int64)
    inside = np.empty(nr, dtype=np.int64)
    for r in prange(nr):
        base = _row_base(r, strides, lo, bshape)
        f = -1
        g = -1
        k = 0
        for j in range(nin):
            v = V[base + j]
            if v <= level:
                if f < 0:
                    f = j
                g = j
                if v <= 0.0:
                    k = 1
        first[r] = f
        last[r] = g
        inside[r] = k
    found = 0
    for d in range(nd):
        ext_lo[d] = bshape[d]
        ext_hi[d] = -1
    for r in range(nr):
        if first[r] < 0:
            continue
        found = max(found, 1 + inside[r])
        rem = r + 0
        for d in range(nd - 2, -1, -1):
            i = rem % bshape[d]
            rem = rem // bshape[d]
            ext_lo[d] = min(ext_lo[d], i)
            ext_hi[d] = max(ext_hi[d], i)
        ext_lo[nd - 1] = min(ext_lo[nd - 1], first[r])
        ext_hi[nd - 1] = max(ext_hi[nd - 1], last[r])
    if found > 0:
        for d in range(nd):
            ext_lo[d] += lo[d]
            ext_hi[d] += lo[d]
    return found


@njit(cache=True, error_model="numpy")
def front_step(V, strides, lo, bshape, active):
    """The largest |V(a) - V(b)| over the neighbour pairs (a, b) of the box, along the axes where `active`, with
    V(a) <= 0 < V(b) or V(b) <= 0 < V(a): one cell of V across its zero level set (units of V). 0 when no pair
    of the box changes sign. Wrapped pairs of periodic axes are not visited.
    """
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    m = 0.0
    for r in range(_n_rows(bshape)):
        base = _row_base(r, strides, lo, bshape)
        rem = r + 0
        for d in range(nd - 2, -1, -1):
            i = rem % bshape[d]
            rem = rem // bshape[d]
            if not active[d] or i + 1 >= bshape[d]:
                continue
            s = strides[d]
            for j in range(nin):
                a = V[base + j]
                b = V[base + j + s]
                if (a <= 0.0) != (b <= 0.0):
                    m = max(m, abs(a - b))
        if active[nd - 1]:
            for j in range(nin - 1):
                a = V[base + j]
                b = V[base + j + 1]
                if (a <= 0.0) != (b <= 0.0):
                    m = max(m, abs(a - b))
    return m


# -- the kernels: each body above compiled twice, serial and parallel ---------------------------------------
# error_model="numpy" (no Python ZeroDivisionError checks; no division above can be by zero) is what lets LLVM
# vectorise the inner loops: about 5 ns per cell and axis for WENO5 on one core.
_SERIAL = {"cache": True, "error_model": "numpy"}
_PARALLEL = {"cache": True, "error_model": "numpy", "parallel": True}


@njit(**_SERIAL)
def lf_terms(V, strides, lo, bshape, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss):
    _lf_terms(V, strides, lo, bshape, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss)


@njit(**_PARALLEL)
def lf_terms_parallel(V, strides, lo, bshape, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss):
    _lf_terms(V, strides, lo, bshape, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss)


@njit(**_SERIAL)
def rk_update(V, strides, lo, bshape, u0, h, diss, dt, a, tube):
    _rk_update(V, strides, lo, bshape, u0, h, diss, dt, a, tube)


@njit(**_PARALLEL)
def rk_update_parallel(V, strides, lo, bshape, u0, h, diss, dt, a, tube):
    _rk_update(V, strides, lo, bshape, u0, h, diss, dt, a, tube)


@njit(**_SERIAL)
def box_gather(V, strides, lo, bshape, out):
    _box_gather(V, strides, lo, bshape, out)


@njit(**_PARALLEL)
def box_gather_parallel(V, strides, lo, bshape, out):
    _box_gather(V, strides, lo, bshape, out)


@njit(**_SERIAL)
def box_extent(V, strides, lo, bshape, level, ext_lo, ext_hi):
    return _box_extent(V, strides, lo, bshape, level, ext_lo, ext_hi)


@njit(**_PARALLEL)
def box_extent_parallel(V, strides, lo, bshape, level, ext_lo, ext_hi):
    return _box_extent(V, strides, lo, bshape, level, ext_lo, ext_hi)


class Kernels:
    """The serial or the parallel set of kernels, chosen per box by the solver."""

    def __init__(self, parallel: bool):
        self.parallel = parallel
        self.lf_terms = lf_terms_parallel if parallel else lf_terms
        self.rk_update = rk_update_parallel if parallel else rk_update
        self.box_gather = box_gather_parallel if parallel else box_gather
        self.box_extent = box_extent_parallel if parallel else box_extent
        self.box_max = box_max


SERIAL, PARALLEL = Kernels(False), Kernels(True)


def fill_ghosts_axis(padded: np.ndarray, axis: int, periodic: bool, box=None) -> None:
    """Refresh the three ghost layers on both sides of `axis` of `padded` (grid shape + 6 per axis), in place.

    Only the cells inside `box` (a tuple of slices, unpadded indices) along the other axes are refreshed:
    they are all a kernel on that box reads. Periodic axes wrap; the others extrapolate linearly away from
    the zero level (as ToolboxLS does), so no spurious zero crossing appears at the boundary, with the slope
    min(|V_0 - V_1|, GHOST_SLOPE_RATIO |V_1 - V_2|): the edge's own step alone feeds back on itself at an inflow
    edge (values coming in from outside the grid) and grows exponentially. Values whose step at the edge is less
    than that ratio times the next one (a distance, any smooth function on a fine enough grid) are extrapolated
    with the edge's own step.
    """
    nd = padded.ndim
    if box is not None:
        view = padded[tuple(slice(None) if i == axis else slice(b.start + GHOST, b.stop + GHOST)
                            for i, b in enumerate(box))]
    else:
        view = padded
    n = padded.shape[axis] - 2 * GHOST

    def sl(i, j=None):
        s = [slice(None)] * nd
        s[axis] = slice(i, j) if j is not None else i
        return tuple(s)

    if periodic:
        view[sl(0, GHOST)] = view[sl(n, n + GHOST)]
        view[sl(n + GHOST, n + 2 * GHOST)] = view[sl(GHOST, 2 * GHOST)]
    else:
        e, f = view[sl(GHOST)], view[sl(GHOST + 1)]
        step = np.abs(e - f) if n < 3 else np.minimum(np.abs(e - f), GHOST_SLOPE_RATIO * np.abs(f - view[sl(GHOST + 2)]))
        slope = np.copysign(step, e)
        for k in range(1, GHOST + 1):
            view[sl(GHOST - k)] = e + k * slope
        e, f = view[sl(n + GHOST - 1)], view[sl(n + GHOST - 2)]
        step = np.abs(e - f) if n < 3 else np.minimum(np.abs(e - f), GHOST_SLOPE_RATIO * np.abs(f - view[sl(n + GHOST - 3)]))
        slope = np.copysign(step, e)
        for k in range(1, GHOST + 1):
            view[sl(n + GHOST - 1 + k)] = e + k * slope


@njit(cache=True, error_model="numpy")
def fill_ghosts_box(V, strides, pshape, lo, bshape, axis, periodic):
    """`fill_ghosts_axis` as a kernel on the flat padded values V: the ghost layers on both sides of `axis`, on
    the lines through the box (lo, bshape) (unpadded indices) along the other axes; the same numbers.

    strides (ndim,) in elements and pshape (ndim,) the padded array's; periodic: wrap instead of extrapolating.
    """
    nd = bshape.shape[0]
    nlines = 1
    for d in range(nd):
        if d != axis:
            nlines *= bshape[d]
    s = strides[axis]
    n = pshape[axis] - 2 * GHOST
    for r in range(nlines):
        rem = r
        base = 0
        for d in range(nd - 1, -1, -1):
            if d == axis:
                continue
            i = rem % bshape[d]
            rem //= bshape[d]
            base += (lo[d] + GHOST + i) * strides[d]
        if periodic:
            for k in range(GHOST):
                V[base + k * s] = V[base + (n + k) * s]
                V[base + (n + GHOST + k) * s] = V[base + (GHOST + k) * s]
        else:
            e = V[base + GHOST * s]
            f = V[base + (GHOST + 1) * s]
            step = abs(e - f)
            if n >= 3:
                step = min(step, GHOST_SLOPE_RATIO * abs(f - V[base + (GHOST + 2) * s]))
            slope = math.copysign(step, e)
            for k in range(1, GHOST + 1):
                V[base + (GHOST - k) * s] = e + k * slope
            e = V[base + (n + GHOST - 1) * s]
            f = V[base + (n + GHOST - 2) * s]
            step = abs(e - f)
            if n >= 3:
                step = min(step, GHOST_SLOPE_RATIO * abs(f - V[base + (n + GHOST - 3) * s]))
            slope = math.copysign(step, e)
            for k in range(1, GHOST + 1):
                V[base + (n + GHOST - 1 + k) * s] = e + k * slope
