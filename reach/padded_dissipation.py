"""The solver's dissipation set-up in two passes over the bounds: their per-axis range and check
(`dissipation_bounds`), then the padded per-cell bounds and the CFL rate field (`fill_padded_dissipation`).

The same numbers as the NumPy expressions they replace in `reach.solver._Stepper` (`_Stepper.fused_setup = False`
runs those): the per-axis minimum and maximum are exact, the rate field is summed over the axes in the same order
(``0 + alpha_0 / dx_0 + alpha_1 / dx_1 + ...``), and the ghost cells stay zero.

The padded arrays can come from a `PaddedPool`, which keeps those of finished solves (zero ghost cells, the
interior overwritten by the next fill) instead of mapping and zeroing fresh memory for every solve.
"""
from __future__ import annotations

import threading

import numpy as np
from numba import njit

from .schemes import _n_rows, _row_base


@njit(cache=True, error_model="numpy")
def _bounds(alpha, amin, amax):
    """amin, amax (nd,) <- the per-axis minimum and maximum of alpha (nd, n); returns whether every entry is
    finite and non-negative."""
    ok = True
    for d in range(alpha.shape[0]):
        lo = np.inf
        hi = -np.inf
        for i in range(alpha.shape[1]):
            a = alpha[d, i]
            if not (a >= 0.0) or a == np.inf:  # NaN fails a >= 0
                ok = False
            lo = min(lo, a)
            hi = max(hi, a)
        amin[d] = lo
        amax[d] = hi
    return ok


def dissipation_bounds(alpha: np.ndarray):
    """Per-axis range of dissipation bounds and whether they are all finite and non-negative.

    Parameters
    ----------
    alpha : numpy.ndarray of float64, shape (nd, *grid.shape)
        Per-axis, per-cell dissipation bounds (units of V per unit of the axis per s), possibly a broadcast view.

    Returns
    -------
    amin, amax : numpy.ndarray, shape (nd,)
        The smallest and largest bound along each axis (only meaningful when `ok`).
    ok : bool
        Whether every bound is finite and >= 0.
    """
    nd = alpha.shape[0]
    if not alpha.flags.c_contiguous or alpha.dtype != np.float64 or alpha.size == 0:
        flat = alpha.reshape(nd, -1)
        ok = bool(np.all(np.isfinite(flat)) and not np.any(flat < 0))
        return flat.min(axis=1), flat.max(axis=1), ok
    amin, amax = np.empty(nd), np.empty(nd)
    ok = _bounds(alpha.reshape(nd, -1), amin, amax)
    return amin, amax, bool(ok)


@njit(cache=True, error_model="numpy")
def _fill(alpha, strides, zero, gshape, alpha_row, inv_dx, alpha_f, rate_f):
    nd = alpha.shape[0]
    nin = gshape[nd - 1]
    for r in range(_n_rows(gshape)):
        base = _row_base(r, strides, zero, gshape)
        o = r * nin
        for j in range(nin):
            s = 0.0
            for d in range(nd):
                a = alpha[d, o + j]
                s += a * inv_dx[d]
                if alpha_row[d] >= 0:
                    alpha_f[alpha_row[d], base + j] = a
            rate_f[base + j] = s


def fill_padded_dissipation(alpha, strides, alpha_row, inv_dx, alpha_f, rate_f) -> None:
    """Write the per-cell bounds and the CFL rate field into the padded layout (ghost cells untouched).

    Parameters
    ----------
    alpha : numpy.ndarray of float64, shape (nd, *grid.shape), C-ordered
        Per-axis, per-cell dissipation bounds.
    strides : numpy.ndarray of int64, shape (nd,)
        Strides of the padded value array, in elements.
    alpha_row : numpy.ndarray of int64, shape (nd,)
        Row of `alpha_f` that holds axis d's bounds, or -1 for an axis not stored per cell.
    inv_dx : numpy.ndarray, shape (nd,)
        1 / grid spacing per axis.
    alpha_f : numpy.ndarray, shape (n_rows, n_padded)
        Receives alpha[d] at the padded flat index of every grid cell, row alpha_row[d].
    rate_f : numpy.ndarray, shape (n_padded,)
        Receives sum_d alpha[d] * inv_dx[d] (1/s) at every grid cell.
    """
    nd = alpha.shape[0]
    gshape = np.array(alpha.shape[1:], dtype=np.int64)
    _fill(alpha.reshape(nd, -1), strides, np.zeros(nd, dtype=np.int64), gshape, alpha_row,
          np.asarray(inv_dx, dtype=float), alpha_f, rate_f)


class PaddedPool:
    """Padded float64 arrays kept between solves: `take` gives rows of a padded layout whose ghost cells are zero,
    `give` returns them when the solve is done.

    Only arrays whose ghost cells are still zero may be given back (the dissipation arrays: the fill writes the
    grid's cells only, and the solver only reads them); their interior is overwritten by the next fill. At most
    `max_bytes` are kept in all (an array that would exceed it is not kept). Thread-safe: concurrent solves each
    take their own arrays.

    Parameters
    ----------
    max_bytes : int
        The most memory kept between solves, bytes.
    """

    def __init__(self, max_bytes: int = 64 * 2 ** 20):
        self.max_bytes = int(max_bytes)
        self._kept = {}  # (rows, padded shape) -> list of arrays
        self._lock = threading.Lock()

    def take(self, rows: int, pshape) -> np.ndarray:
        """An array of shape (rows, prod(pshape)), zero at least in the ghost cells of the padded shape `pshape`
        (fresh zeros when none is kept)."""
        key = (int(rows), tuple(int(n) for n in pshape))
        with self._lock:
            kept = self._kept.get(key)
            if kept:
                return kept.pop()
        return np.zeros((key[0], int(np.prod(key[1], dtype=np.int64))))

    def give(self, arr: np.ndarray, pshape) -> None:
        """Keep `arr` (rows, prod(pshape)), its ghost cells zero, for a later `take`, within `max_bytes`."""
        key = (int(arr.shape[0]), tuple(int(n) for n in pshape))
        with self._lock:
            if arr.nbytes + self.kept_bytes() <= self.max_bytes:
                self._kept.setdefault(key, []).append(arr)

    def kept_bytes(self) -> int:
        """The memory the pool holds, bytes."""
        return sum(a.nbytes for kept in self._kept.values() for a in kept)

    def clear(self) -> None:
        """Release every kept array."""
        with self._lock:
            self._kept.clear()


#: the pool of the solver's dissipation arrays (`reach.solver`)
PADDED_POOL = PaddedPool()


def padded_dissipation(alpha, pshape, strides, inv_dx, use_global: bool, fused: bool = True,
                       pool: PaddedPool | None = None):
    """The solver's dissipation arrays: constant per-axis bounds where they are, per-cell ones in the padded
    layout elsewhere, and the CFL rate field.

    Parameters
    ----------
    alpha : numpy.ndarray of float64, shape (nd, *grid.shape)
        Per-axis, per-cell dissipation bounds (possibly a broadcast view).
    pshape : tuple of int
        Shape of the padded value array.
    strides : numpy.ndarray of int64, shape (nd,)
        Its strides, in elements.
    inv_dx : numpy.ndarray, shape (nd,)
        1 / grid spacing per axis.
    use_global : bool
        Global Lax-Friedrichs: every axis takes its largest bound everywhere (no per-cell bounds).
    fused : bool, optional
        The two Numba passes (default; for a C-ordered `alpha`); False: the NumPy expressions (the same numbers).
    pool : PaddedPool, optional
        Where the fused path takes `alpha_f` and `rate_f` from (give them back when the solve is done); default
        fresh arrays.

    Returns
    -------
    tuple or None
        None when a bound is negative or not finite; else (amax (nd,), alpha_row (nd,) int64: the row of alpha_f
        holding axis d's per-cell bounds or -1, alpha_f (rows, prod(pshape)) or a (1, 1) placeholder, rate_f
        (prod(pshape),) sum_d alpha_d / dx_d (1/s) or None, rate_c: that rate as one float when every axis is
        constant, else None).
    """
    nd = alpha.shape[0]
    fused = fused and alpha.flags.c_contiguous and alpha.dtype == np.float64
    if fused:
        amin, amax, ok = dissipation_bounds(alpha)
    else:
        ok = bool(np.all(np.isfinite(alpha)) and not np.any(alpha < 0))
    if not ok:
        return None
    if not fused:
        amax = alpha.reshape(nd, -1).max(axis=1)
    alpha_row = np.full(nd, -1, dtype=np.int64)
    full = [] if use_global else [d for d in range(nd) if amax[d] > 0 and (
        amin[d] != amax[d] if fused else not np.all(alpha[d] == alpha[d].flat[0]))]
    if not full:
        return amax, alpha_row, np.zeros((1, 1)), None, float(np.sum(amax * inv_dx))
    alpha_row[full] = np.arange(len(full))
    n_padded = int(np.prod(pshape))
    if fused:
        if pool is None:
            alpha_f, rate_f = np.zeros((len(full), n_padded)), np.zeros((1, n_padded))
        else:
            alpha_f, rate_f = pool.take(len(full), pshape), pool.take(1, pshape)
        rate_f = rate_f.reshape(n_padded)
        fill_padded_dissipation(alpha, strides, alpha_row, inv_dx, alpha_f, rate_f)
        return amax, alpha_row, alpha_f, rate_f, None
    ghost = (pshape[0] - alpha.shape[1]) // 2
    inner = tuple(slice(ghost, ghost + n) for n in alpha.shape[1:])
    alpha_f = np.zeros((len(full),) + tuple(pshape))
    for r, d in enumerate(full):
        alpha_f[(r,) + inner] = alpha[d]
    rate = np.zeros(tuple(pshape))
    for d in range(nd):
        rate[inner] += alpha[d] * inv_dx[d]
    return amax, alpha_row, alpha_f.reshape(len(full), -1), rate.reshape(-1), None
