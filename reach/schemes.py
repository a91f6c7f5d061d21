"""Upwind one-sided derivatives (first order, ENO2, WENO5) and the fused Numba kernels of the solver.

Each scheme is written once, for one axis, as a function of the seven values around a cell
(`_first`, `_eno2`, `_weno5`: D- and D+ from v[-3..3]). The kernels below apply it along every
axis of a padded value array of any dimension: the array is handled as a flat vector with one
stride per axis, and the cells of the active box are visited row by row (a row runs along the last,
contiguous axis). So one compiled kernel serves 2-, 3- and 4-D grids, every axis and every box, and
no new grid, parameter value or number of output times ever compiles anything.

Kernels (all `cache=True`; each in a serial and a `parallel=True` version, over rows, see `Kernels`):
- `lf_terms`: for every cell of the box, p = sign (D- + D+) / 2 per axis and the Lax-Friedrichs
  dissipation 1/2 sum_i alpha_i (D+_i - D-_i), in one pass;
- `rk_update`: the TVD Runge-Kutta combination V <- a u0 + (1 - a) (V + dt (diss - H)) in place, with the
  tube-mode minimum;
- `box_gather`, `box_extent`, `box_max`: copy the box, find the extent of {V <= 0}, max of a field.

`maxnum32` is the float32 maximum that lets the systems' heading loops vectorise (`reach.bafrs_kernels`).
"""
import math

import numpy as np
from llvmlite import ir as llvm_ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

GHOST = 3  # ghost cells per side (the WENO5 stencil)

SCHEMES = {"first": 0, "eno2": 1, "weno5": 2}
ORDER = {"first": 1, "eno2": 2, "weno5": 5}


# -- the one-axis stencils --------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _first(m2, m1, c, p1, p2, inv):
    """First-order one-sided differences D- = (v_i - v_{i-1}) / dx and D+ = (v_{i+1} - v_i) / dx."""
    return (c - m1) * inv, (p1 - c) * inv


@njit(cache=True, inline="always")
def _eno2(m2, m1, c, p1, p2, inv):
    """Second-order ENO one-sided derivatives (the smaller second difference chooses the stencil)."""
    d2m = m2 - 2.0 * m1 + c  # second differences (times dx^2) centred at i-1, i, i+1
    d20 = m1 - 2.0 * c + p1
    d2p = c - 2.0 * p1 + p2
    cl = d2m if abs(d2m) < abs(d20) else d20
    cr = d20 if abs(d20) < abs(d2p) else d2p
    return (c - m1 + 0.5 * cl) * inv, (p1 - c - 0.5 * cr) * inv


@njit(cache=True, inline="always")
def _weno5_combine(v1, v2, v3, v4, v5):
    """Jiang-Peng WENO5 combination of five consecutive first differences (Osher-Fedkiw epsilon).

    The smoothness indicators are scaled by 1 / max(v^2) (the weights do not change: epsilon scales with the
    same factor), so that the weights a_k = c_k / (s_k + eps)^2 can be normalised with one division
    (multiplied through by the product of the three denominators) without overflow for any magnitude.
    """
    s1 = (13.0 / 12.0) * (v1 - 2.0 * v2 + v3) * (v1 - 2.0 * v2 + v3) \
        + 0.25 * (v1 - 4.0 * v2 + 3.0 * v3) * (v1 - 4.0 * v2 + 3.0 * v3)
    s2 = (13.0 / 12.0) * (v2 - 2.0 * v3 + v4) * (v2 - 2.0 * v3 + v4) + 0.25 * (v2 - v4) * (v2 - v4)
    s3 = (13.0 / 12.0) * (v3 - 2.0 * v4 + v5) * (v3 - 2.0 * v4 + v5) \
        + 0.25 * (3.0 * v3 - 4.0 * v4 + v5) * (3.0 * v3 - 4.0 * v4 + v5)
    m = max(v1 * v1, v2 * v2, v3 * v3, v4 * v4, v5 * v5)
    sc = 1.0 / (m + 1e-300)  # s_k * sc <= 30
    q1 = (s1 * sc + 1e-6) * (s1 * sc + 1e-6)
    q2 = (s2 * sc + 1e-6) * (s2 * sc + 1e-6)
    q3 = (s3 * sc + 1e-6) * (s3 * sc + 1e-6)
    a1 = 0.1 * q2 * q3  # = 0.1 / q1 times q1 q2 q3
    a2 = 0.6 * q1 * q3
    a3 = 0.3 * q1 * q2
    p1 = (1.0 / 3.0) * v1 - (7.0 / 6.0) * v2 + (11.0 / 6.0) * v3
    p2 = (-1.0 / 6.0) * v2 + (5.0 / 6.0) * v3 + (1.0 / 3.0) * v4
    p3 = (1.0 / 3.0) * v3 + (5.0 / 6.0) * v4 - (1.0 / 6.0) * v5
    return (a1 * p1 + a2 * p2 + a3 * p3) / (a1 + a2 + a3)


@njit(cache=True, inline="always")
def _weno5(m3, m2, m1, c, p1, p2, p3, inv):
    """Fifth-order WENO one-sided derivatives (Jiang and Peng 2000) from v[-3..3]."""
    d0 = (m2 - m3) * inv
    d1 = (m1 - m2) * inv
    d2 = (c - m1) * inv
    d3 = (p1 - c) * inv
    d4 = (p2 - p1) * inv
    d5 = (p3 - p2) * inv
    return _weno5_combine(d0, d1, d2, d3, d4), _weno5_combine(d5, d4, d3, d2, d1)


@intrinsic
def maxnum32(typingctx, a, b):
    """max(a, b) of two float32 as LLVM's `llvm.maxnum.f32`, exact: unlike the builtin `max` (a compare and
    a select), a loop reducing with it is vectorised (8 or 16 headings per instruction)."""
    sig = types.float32(types.float32, types.float32)

    def codegen(context, builder, signature, args):
        f32 = llvm_ir.FloatType()
        fn = cgutils.get_or_insert_function(builder.module, llvm_ir.FunctionType(f32, [f32, f32]), "llvm.maxnum.f32")
        return builder.call(fn, args)

    return sig, codegen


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
def lf_row(V, strides, base, o, nin, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss):
    """`_lf_terms` for one run of `nin` cells along the last axis: padded flat index `base`, output offset `o`.

    Shared by the box kernels (one run per row of the box) and the narrow-band kernels (`reach.narrowband`,
    one run per segment of the band).
    """
    nd = strides.shape[0]
    ds = diss[o:o + nin]
    for j in range(nin):
        ds[j] = 0.0
    for d in range(nd):
        pd = p[d, o:o + nin]
        if not active[d]:
            for j in range(nin):
                pd[j] = 0.0
            continue
        s = strides[d]
        inv = inv_dx[d]
        ar = alpha_row[d]
        al = alpha_c[d, 0:nin] if ar < 0 else alpha_f[ar, base:base + nin]
        b = base - 3 * s
        vm3 = V[b:b + nin]
        vm2 = V[b + s:b + s + nin]
        vm1 = V[b + 2 * s:b + 2 * s + nin]
        v0 = V[base:base + nin]
        vp1 = V[base + s:base + s + nin]
        vp2 = V[base + 2 * s:base + 2 * s + nin]
        vp3 = V[base + 3 * s:base + 3 * s + nin]
        if scheme == 2:
            for j in range(nin):
                dl, dr = _weno5(vm3[j], vm2[j], vm1[j], v0[j], vp1[j], vp2[j], vp3[j], inv)
                pd[j] = sign * 0.5 * (dl + dr)
                ds[j] += 0.5 * al[j] * (dr - dl)
        elif scheme == 1:
            for j in range(nin):
                dl, dr = _eno2(vm2[j], vm1[j], v0[j], vp1[j], vp2[j], inv)
                pd[j] = sign * 0.5 * (dl + dr)
                ds[j] += 0.5 * al[j] * (dr - dl)
        else:
            for j in range(nin):
                dl, dr = _first(vm2[j], vm1[j], v0[j], vp1[j], vp2[j], inv)
                pd[j] = sign * 0.5 * (dl + dr)
                ds[j] += 0.5 * al[j] * (dr - dl)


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
    """`_rk_update` for one run of `nin` cells: padded flat index `base`, offset `o` into u0, h and diss."""
    b = 1.0 - a
    v = V[base:base + nin]
    u = u0[o:o + nin]
    hh = h[o:o + nin]
    ds = diss[o:o + nin]
    if tube:
        for j in range(nin):
            v[j] = min(a * u[j] + b * (v[j] + dt * (ds[j] - hh[j])), u[j])
    else:
        for j in range(nin):
            v[j] = a * u[j] + b * (v[j] + dt * (ds[j] - hh[j]))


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
def _box_extent(V, strides, lo, bshape, ext_lo, ext_hi):
    """Index range (unpadded, per axis) of the cells of the box with V <= 0: ext_lo, ext_hi inclusive.

    Returns False (and leaves ext_* untouched) when there is no such cell.
    """
    nd = bshape.shape[0]
    nin = bshape[nd - 1]
    nr = _n_rows(bshape)
    first = np.empty(nr, dtype=np.int64)
    last = np.empty(nr, dtype=np.int64)
    for r in prange(nr):
        base = _row_base(r, strides, lo, bshape)
        f = -1
        g = -1
        for j in range(nin):
            if V[base + j] <= 0.0:
                if f < 0:
                    f = j
                g = j
        first[r] = f
        last[r] = g
    found = False
    for d in range(nd):
        ext_lo[d] = bshape[d]
        ext_hi[d] = -1
    for r in range(nr):
        if first[r] < 0:
            continue
        found = True
        rem = r + 0
        for d in range(nd - 2, -1, -1):
            i = rem % bshape[d]
            rem = rem // bshape[d]
            if i < ext_lo[d]:
                ext_lo[d] = i
            if i > ext_hi[d]:
                ext_hi[d] = i
        if first[r] < ext_lo[nd - 1]:
            ext_lo[nd - 1] = first[r]
        if last[r] > ext_hi[nd - 1]:
            ext_hi[nd - 1] = last[r]
    if found:
        for d in range(nd):
            ext_lo[d] += lo[d]
            ext_hi[d] += lo[d]
    return found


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
def box_extent(V, strides, lo, bshape, ext_lo, ext_hi):
    return _box_extent(V, strides, lo, bshape, ext_lo, ext_hi)


@njit(**_PARALLEL)
def box_extent_parallel(V, strides, lo, bshape, ext_lo, ext_hi):
    return _box_extent(V, strides, lo, bshape, ext_lo, ext_hi)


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
    the zero level (as ToolboxLS does), so no spurious zero crossing appears at the boundary.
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
        slope = np.copysign(np.abs(e - f), e)
        for k in range(1, GHOST + 1):
            view[sl(GHOST - k)] = e + k * slope
        e, f = view[sl(n + GHOST - 1)], view[sl(n + GHOST - 2)]
        slope = np.copysign(np.abs(e - f), e)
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
            slope = math.copysign(abs(e - f), e)
            for k in range(1, GHOST + 1):
                V[base + (GHOST - k) * s] = e + k * slope
            e = V[base + (n + GHOST - 1) * s]
            f = V[base + (n + GHOST - 2) * s]
            slope = math.copysign(abs(e - f), e)
            for k in range(1, GHOST + 1):
                V[base + (n + GHOST - 1 + k) * s] = e + k * slope
