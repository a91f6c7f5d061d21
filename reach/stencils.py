"""The one-axis upwind stencils (first order, ENO2, WENO5) and the kernel body that applies them to a run of cells.

Each scheme is written once, for one axis, as a function of the values around a cell (`_first`, `_eno2`,
`_weno5`: D- and D+ from v[-3..3]). `lf_row` applies it along every axis to one run of consecutive cells of a
padded value array seen as a flat vector with one stride per axis; the box kernels of `reach.schemes` and the
narrow-band kernels of `reach.narrowband` call it once per run.

Along the run's own (last, contiguous) axis WENO5 is evaluated per cell interface (`_weno5_pair`): D+ at cell i
and D- at cell i + 1 are WENO5 combinations of the same five first differences in opposite orders, so they share
their smoothness indicators and weights; computing both at once does that work once per interface instead of
twice per cell. Along the other axes a cell's neighbours lie in other runs, and each cell is evaluated on its own.
The per-cell form on every axis (`WENO5_PER_CELL`, the scheme code of before) gives the same numbers to rounding.

`lf_row` indexes the arrays directly with unsigned indices (`_lf_row_indexed`) instead of taking views of each
run (`_lf_row_sliced`, the body of before, still run for a scheme code plus `SLICED_ROWS` and for runs longer than
`INDEXED_RUN_MAX`): the same arithmetic, so the same numbers bit for bit, without the per-run cost of creating and
reference-counting some thirty views (about a tenth of the derivatives' time on the BA-FRS band's runs).
"""
import numpy as np
from llvmlite import ir as llvm_ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

GHOST = 3  # ghost cells per side (the WENO5 stencil)

SCHEMES = {"first": 0, "eno2": 1, "weno5": 2}
# the scheme code of WENO5 evaluated per cell (D- and D+ each from its own smoothness indicators), as before the
# per-interface evaluation: the same numbers to rounding, about a third slower (`reach.solver._Stepper.weno_pairs`)
WENO5_PER_CELL = 3
ORDER = {"first": 1, "eno2": 2, "weno5": 5}
# added to a scheme code: `lf_row` runs the body of before, which takes array views (slices) of each run
# (`_lf_row_sliced`; the same numbers, slower: `reach.solver._Stepper.indexed_rows`)
SLICED_ROWS = 4
# runs longer than this take the views anyway: on a box's long rows their cost is negligible, and the indexed body
# measured a percent or two slower there (the narrow band's runs along the BA-FRS belief axis are 24-41 cells)
INDEXED_RUN_MAX = 64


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


@njit(cache=True, inline="always")
def _weno5_pair(v1, v2, v3, v4, v5):
    """(`_weno5_combine`(v1..v5), `_weno5_combine`(v5..v1)) with the smoothness indicators computed once.

    At the interface between cells i and i + 1, with v1..v5 the first differences v[i-1] - v[i-2] ..
    v[i+3] - v[i+2] (times 1 / dx), the first is D- at i + 1 and the second D+ at i. Reversing the five
    differences swaps the first and third smoothness indicators and keeps the second, so both combinations
    share them, the scale and the products of the weights.
    """
    t1 = v1 - 2.0 * v2 + v3
    u1 = v1 - 4.0 * v2 + 3.0 * v3
    t2 = v2 - 2.0 * v3 + v4
    u2 = v2 - v4
    t3 = v3 - 2.0 * v4 + v5
    u3 = 3.0 * v3 - 4.0 * v4 + v5
    s1 = (13.0 / 12.0) * t1 * t1 + 0.25 * u1 * u1
    s2 = (13.0 / 12.0) * t2 * t2 + 0.25 * u2 * u2
    s3 = (13.0 / 12.0) * t3 * t3 + 0.25 * u3 * u3
    m = max(v1 * v1, v2 * v2, v3 * v3, v4 * v4, v5 * v5)
    sc = 1.0 / (m + 1e-300)
    q1 = (s1 * sc + 1e-6) * (s1 * sc + 1e-6)
    q2 = (s2 * sc + 1e-6) * (s2 * sc + 1e-6)
    q3 = (s3 * sc + 1e-6) * (s3 * sc + 1e-6)
    q12 = q1 * q2
    q13 = q1 * q3
    q23 = q2 * q3
    # forward (v1..v5): weights 0.1 / q1, 0.6 / q2, 0.3 / q3 times q1 q2 q3
    a1 = 0.1 * q23
    a2 = 0.6 * q13
    a3 = 0.3 * q12
    f1 = (1.0 / 3.0) * v1 - (7.0 / 6.0) * v2 + (11.0 / 6.0) * v3
    f2 = (-1.0 / 6.0) * v2 + (5.0 / 6.0) * v3 + (1.0 / 3.0) * v4
    f3 = (1.0 / 3.0) * v3 + (5.0 / 6.0) * v4 - (1.0 / 6.0) * v5
    # reversed (v5..v1): the indicators of its stencils are s3, s2, s1
    b1 = 0.1 * q12
    b2 = 0.6 * q13
    b3 = 0.3 * q23
    g1 = (1.0 / 3.0) * v5 - (7.0 / 6.0) * v4 + (11.0 / 6.0) * v3
    g2 = (-1.0 / 6.0) * v4 + (5.0 / 6.0) * v3 + (1.0 / 3.0) * v2
    g3 = (1.0 / 3.0) * v3 + (5.0 / 6.0) * v2 - (1.0 / 6.0) * v1
    return (a1 * f1 + a2 * f2 + a3 * f3) / (a1 + a2 + a3), (b1 * g1 + b2 * g2 + b3 * g3) / (b1 + b2 + b3)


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



# unsigned index constants: an index of type uint64 needs no wrap-around check for negative values (numba adds
# one to every signed index), so loops that index the arrays directly still vectorise; an int64 operand would turn
# the sum into a float64, so every index term below is uint64
_U1, _U2, _U3, _U4, _U5, _U6 = (np.uint64(i) for i in range(1, 7))


@njit(cache=True, inline="always", error_model="numpy")
def lf_row(V, strides, base, o, nin, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss):
    """Costates and Lax-Friedrichs dissipation for one run of `nin` cells along the last axis.

    V: padded values, flat; base: padded flat index of the run's first cell; o: its offset in the outputs
    p (ndim, n) = sign (D- + D+) / 2 per axis and diss (n,) = 1/2 sum_i alpha_i (D+_i - D-_i). Scheme 0/1/2 (first,
    ENO2, WENO5; WENO5 per interface along the last axis, see `_weno5_pair`) or `WENO5_PER_CELL`, each plus
    `SLICED_ROWS` for the body of before (`_lf_row_sliced`: the same numbers), which runs longer than
    `INDEXED_RUN_MAX` cells take too. Shared by the box kernels (one run per row of the box) and the narrow-band
    kernels (`reach.narrowband`, one run per segment of the band).
    """
    if scheme >= SLICED_ROWS:
        _lf_row_sliced(V, strides, base, o, nin, inv_dx, scheme - SLICED_ROWS, sign, active, alpha_c, alpha_row,
                       alpha_f, p, diss)
    elif nin > INDEXED_RUN_MAX:  # a long run (a box's row): the views' cost is spread over many cells
        _lf_row_sliced(V, strides, base, o, nin, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss)
    else:
        _lf_row_indexed(V, strides, base, o, nin, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p,
                        diss)


@njit(cache=True, inline="always", error_model="numpy")
def _lf_row_indexed(V, strides, base, o, nin, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss):
    """`lf_row` with every array indexed directly by uint64 indices: no array views, whose creation and reference
    counting cost about 0.2 us per run of cells (a third of the work on the BA-FRS's band, whose runs are some 40
    cells long); the same arithmetic in the same order as `_lf_row_sliced`, so the same numbers."""
    nd = strides.shape[0]
    n = np.uint64(nin)
    uo = np.uint64(o)
    ub = np.uint64(base)
    for j in range(n):
        diss[uo + j] = 0.0
    for d in range(nd):
        ud = np.uint64(d)
        if not active[d]:
            for j in range(n):
                p[ud, uo + j] = 0.0
            continue
        inv = inv_dx[d]
        ar = alpha_row[d]
        per_cell = ar >= 0  # the bounds of axis d per cell (row ar of alpha_f), or the constant row d of alpha_c
        ua = np.uint64(ar if per_cell else 0)
        if scheme == 2 and d == nd - 1:
            # along the run: interface k + 1 (between cells k and k + 1) gives D+ of cell k and D- of cell k + 1,
            # which cell k + 1 takes from this iteration (a first-order recurrence, which LLVM vectorises)
            w = ub - _U3
            dl, _ = _weno5_pair((V[w + _U1] - V[w]) * inv, (V[w + _U2] - V[w + _U1]) * inv,
                                (V[w + _U3] - V[w + _U2]) * inv, (V[w + _U4] - V[w + _U3]) * inv,
                                (V[w + _U5] - V[w + _U4]) * inv)
            for k in range(n):
                q = w + k
                dnext, dr = _weno5_pair((V[q + _U2] - V[q + _U1]) * inv, (V[q + _U3] - V[q + _U2]) * inv,
                                        (V[q + _U4] - V[q + _U3]) * inv, (V[q + _U5] - V[q + _U4]) * inv,
                                        (V[q + _U6] - V[q + _U5]) * inv)
                p[ud, uo + k] = sign * 0.5 * (dl + dr)
                al = alpha_f[ua, ub + k] if per_cell else alpha_c[ud, k]
                diss[uo + k] += 0.5 * al * (dr - dl)
                dl = dnext
            continue
        s1 = np.uint64(strides[d])
        s2 = s1 + s1
        s3 = s2 + s1
        s4 = s3 + s1
        s5 = s4 + s1
        s6 = s5 + s1
        b = ub - s3  # the cell three strides before the run's first
        if scheme == 2 or scheme == WENO5_PER_CELL:
            for j in range(n):
                q = b + j
                dl, dr = _weno5(V[q], V[q + s1], V[q + s2], V[q + s3], V[q + s4], V[q + s5], V[q + s6], inv)
                p[ud, uo + j] = sign * 0.5 * (dl + dr)
                al = alpha_f[ua, ub + j] if per_cell else alpha_c[ud, j]
                diss[uo + j] += 0.5 * al * (dr - dl)
        elif scheme == 1:
            for j in range(n):
                q = b + j
                dl, dr = _eno2(V[q + s1], V[q + s2], V[q + s3], V[q + s4], V[q + s5], inv)
                p[ud, uo + j] = sign * 0.5 * (dl + dr)
                al = alpha_f[ua, ub + j] if per_cell else alpha_c[ud, j]
                diss[uo + j] += 0.5 * al * (dr - dl)
        else:
            for j in range(n):
                q = b + j
                dl, dr = _first(V[q + s1], V[q + s2], V[q + s3], V[q + s4], V[q + s5], inv)
                p[ud, uo + j] = sign * 0.5 * (dl + dr)
                al = alpha_f[ua, ub + j] if per_cell else alpha_c[ud, j]
                diss[uo + j] += 0.5 * al * (dr - dl)


@njit(cache=True, inline="always", error_model="numpy")
def _lf_row_sliced(V, strides, base, o, nin, inv_dx, scheme, sign, active, alpha_c, alpha_row, alpha_f, p, diss):
    """`lf_row` as before `_lf_row_indexed`: array views (slices) of the run's cells along each axis, indexed from
    0 (scheme 0/1/2 or `WENO5_PER_CELL`, without `SLICED_ROWS`)."""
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
        if scheme == 2 and d == nd - 1:
            # along the run: interface k + 1 (between cells k and k + 1) gives D+ of cell k and D- of cell k + 1,
            # which cell k + 1 takes from this iteration (a first-order recurrence, which LLVM vectorises)
            w = V[base - 3:base + nin + 3]
            dl, _ = _weno5_pair((w[1] - w[0]) * inv, (w[2] - w[1]) * inv, (w[3] - w[2]) * inv, (w[4] - w[3]) * inv,
                                (w[5] - w[4]) * inv)
            for k in range(nin):
                dnext, dr = _weno5_pair((w[k + 2] - w[k + 1]) * inv, (w[k + 3] - w[k + 2]) * inv,
                                        (w[k + 4] - w[k + 3]) * inv, (w[k + 5] - w[k + 4]) * inv,
                                        (w[k + 6] - w[k + 5]) * inv)
                pd[k] = sign * 0.5 * (dl + dr)
                ds[k] += 0.5 * al[k] * (dr - dl)
                dl = dnext
            continue
        b = base - 3 * s
        vm3 = V[b:b + nin]
        vm2 = V[b + s:b + s + nin]
        vm1 = V[b + 2 * s:b + 2 * s + nin]
        v0 = V[base:base + nin]
        vp1 = V[base + s:base + s + nin]
        vp2 = V[base + 2 * s:base + 2 * s + nin]
        vp3 = V[base + 3 * s:base + 3 * s + nin]
        if scheme == 2 or scheme == WENO5_PER_CELL:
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
