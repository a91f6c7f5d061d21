"""The Numba kernels of the joint (x, y, q) belief system: its Hamiltonian and its dissipation bounds.

The Hamiltonian is a maximum (or minimum) over each cell's heading samples. `joint_hamiltonian` reduces over
the headings in the innermost loop with `maxnum64` / `minnum64` (LLVM's `llvm.maxnum.f64` / `llvm.minnum.f64`,
exact), which LLVM vectorises; `joint_hamiltonian_before`, the earlier loop order (headings outside, the belief
axis inside, with the builtin `max` / `min`), is kept for the benchmark (`benchmarks/bench_analysis.py`). Both
evaluate the same expression per (cell, heading); under `fastmath` the two loop orders may round it differently
in the last bit (|difference| <= a few 1e-16 relative).
"""
from __future__ import annotations

from llvmlite import ir as llvm_ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic


def _float64_intrinsic(llvm_name: str):
    def impl(typingctx, a, b):
        sig = types.float64(types.float64, types.float64)

        def codegen(context, builder, signature, args):
            f64 = llvm_ir.DoubleType()
            fn = cgutils.get_or_insert_function(builder.module, llvm_ir.FunctionType(f64, [f64, f64]), llvm_name)
            return builder.call(fn, args)

        return sig, codegen

    return impl


@intrinsic
def maxnum64(typingctx, a, b):
    """max(a, b) of two float64 as LLVM's `llvm.maxnum.f64`, exact: unlike the builtin `max` (a compare and a
    select), a loop reducing with it is vectorised. Of a NaN and a number it returns the number."""
    return _float64_intrinsic("llvm.maxnum.f64")(typingctx, a, b)


@intrinsic
def minnum64(typingctx, a, b):
    """min(a, b) of two float64 as LLVM's `llvm.minnum.f64`, exact (see `maxnum64`)."""
    return _float64_intrinsic("llvm.minnum.f64")(typingctx, a, b)


@njit(cache=True, parallel=True, fastmath=True)
def joint_hamiltonian(p, start, bshape, ny, qaxis, gq, ev, Ls, Dl, maximise, out):
    """H over a box of the (x, y, q) grid: p (3, ncell) in box order, out (ncell,).

    ev (nxy, 2, nh) = v (cos u, sin u) of each cell's heading samples, Ls (nxy, nh) = P(u|λ'),
    Dl = P(u|λ*) - P(u|λ') (so q' = gq(q) Dl / (Ls + q Dl), gq = gamma q (1 - q)); start (3,) and bshape (3,)
    int64: the box's first index and shape; ny: the grid's y size. H = max (maximise) or min over the samples
    of p_x ev_x + p_y ev_y + p_q q'. Per cell, the inner loop runs over the headings (contiguous), reduced with
    `maxnum64` / `minnum64`.
    """
    nbx, nby, nbq = bshape[0], bshape[1], bshape[2]
    nh = Ls.shape[1]
    q0 = start[2]
    for r in prange(nbx * nby):
        ix = r // nby + start[0]
        iy = r % nby + start[1]
        cxy = ix * ny + iy
        o = r * nbq
        ex = ev[cxy, 0]
        ey = ev[cxy, 1]
        lo = Ls[cxy]
        dl = Dl[cxy]
        for kq in range(nbq):
            c = o + kq
            px = p[0, c]
            py = p[1, c]
            pq = p[2, c]
            q = qaxis[q0 + kq]
            g = gq[q0 + kq]
            if maximise:
                best = -1e300
                for j in range(nh):
                    d = dl[j]
                    den = maxnum64(lo[j] + q * d, 1e-300)
                    best = maxnum64(best, px * ex[j] + py * ey[j] + pq * g * d / den)
            else:
                best = 1e300
                for j in range(nh):
                    d = dl[j]
                    den = maxnum64(lo[j] + q * d, 1e-300)
                    best = minnum64(best, px * ex[j] + py * ey[j] + pq * g * d / den)
            out[c] = best


@njit(cache=True, parallel=True, fastmath=True)
def joint_hamiltonian_before(p, start, bshape, ny, qaxis, gq, ev, Ls, Dl, maximise, out):
    """`joint_hamiltonian` in the earlier loop order (headings outside, the belief axis inside, builtin max /
    min); same arguments, the same values up to the last bit. Kept for the benchmark."""
    nbx, nby, nbq = bshape[0], bshape[1], bshape[2]
    nh = Ls.shape[1]
    q0 = start[2]
    for r in prange(nbx * nby):
        ix = r // nby + start[0]
        iy = r % nby + start[1]
        cxy = ix * ny + iy
        o = r * nbq
        for kq in range(nbq):
            out[o + kq] = -1e300 if maximise else 1e300
        for j in range(nh):
            lo = Ls[cxy, j]
            d = Dl[cxy, j]
            ex = ev[cxy, 0, j]
            ey = ev[cxy, 1, j]
            if maximise:
                for kq in range(nbq):
                    c = o + kq
                    den = max(lo + qaxis[q0 + kq] * d, 1e-300)
                    v = p[0, c] * ex + p[1, c] * ey + p[2, c] * gq[q0 + kq] * d / den
                    out[c] = max(out[c], v)
            else:
                for kq in range(nbq):
                    c = o + kq
                    den = max(lo + qaxis[q0 + kq] * d, 1e-300)
                    v = p[0, c] * ex + p[1, c] * ey + p[2, c] * gq[q0 + kq] * d / den
                    out[c] = min(out[c], v)


@njit(cache=True, parallel=True)
def joint_dissipation(nx, ny, qaxis, gq, ev, Lo, Dl, out):
    """Per-cell bounds of |f_i| over the heading samples: out (3, nx, ny, nq) (arguments as in
    `joint_hamiltonian`, Lo = P(u|λ'))."""
    nh = Lo.shape[1]
    nq = qaxis.shape[0]
    for r in prange(nx * ny):
        ix = r // ny
        iy = r % ny
        ax = 0.0
        ay = 0.0
        for j in range(nh):
            ax = max(ax, abs(ev[r, 0, j]))
            ay = max(ay, abs(ev[r, 1, j]))
        for kq in range(nq):
            q = qaxis[kq]
            aq = 0.0
            for j in range(nh):
                den = max(Lo[r, j] + q * Dl[r, j], 1e-300)
                aq = max(aq, abs(gq[kq] * Dl[r, j] / den))
            out[0, ix, iy, kq] = ax
            out[1, ix, iy, kq] = ay
            out[2, ix, iy, kq] = aq
