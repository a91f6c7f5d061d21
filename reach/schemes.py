"""Upwind one-sided derivatives along one axis: first order, ENO2 and WENO5.

Each kernel is written once for one axis of an array viewed as (A, N + 6, B): A the product of the
axes before, N the axis (with three ghost cells on each side), B the product of the axes after. So
the same compiled kernel serves every axis of a grid of any dimension.
Outputs `left` and `right` have shape (A, N, B): the derivatives from below (D-) and above (D+).
"""
import numpy as np
from numba import njit, prange

GHOST = 3  # ghost cells per side (the WENO5 stencil)


@njit(cache=True, parallel=True)
def upwind_first(phi, dx, left, right):
    """First-order one-sided differences D- = (phi_i - phi_{i-1}) / dx and D+ = (phi_{i+1} - phi_i) / dx."""
    A, Np, B = phi.shape
    N = Np - 6
    inv = 1.0 / dx
    for k in prange(A * N):
        a = k // N
        i = k - a * N + 3
        for b in range(B):
            c = phi[a, i, b]
            left[a, i - 3, b] = (c - phi[a, i - 1, b]) * inv
            right[a, i - 3, b] = (phi[a, i + 1, b] - c) * inv


@njit(cache=True, parallel=True)
def upwind_eno2(phi, dx, left, right):
    """Second-order ENO one-sided derivatives (the smaller second difference chooses the stencil)."""
    A, Np, B = phi.shape
    N = Np - 6
    inv = 1.0 / dx
    for k in prange(A * N):
        a = k // N
        i = k - a * N + 3
        for b in range(B):
            pm2 = phi[a, i - 2, b]
            pm1 = phi[a, i - 1, b]
            p0 = phi[a, i, b]
            pp1 = phi[a, i + 1, b]
            pp2 = phi[a, i + 2, b]
            d2m = pm2 - 2.0 * pm1 + p0   # second differences (times dx^2) centred at i-1, i, i+1
            d20 = pm1 - 2.0 * p0 + pp1
            d2p = p0 - 2.0 * pp1 + pp2
            cl = d2m if abs(d2m) < abs(d20) else d20
            cr = d20 if abs(d20) < abs(d2p) else d2p
            left[a, i - 3, b] = (p0 - pm1 + 0.5 * cl) * inv
            right[a, i - 3, b] = (pp1 - p0 - 0.5 * cr) * inv


@njit(cache=True, inline="always")
def _weno5(v1, v2, v3, v4, v5):
    """Jiang-Peng WENO5 combination of five consecutive first differences (Osher-Fedkiw epsilon)."""
    s1 = 13.0 / 12.0 * (v1 - 2.0 * v2 + v3) ** 2 + 0.25 * (v1 - 4.0 * v2 + 3.0 * v3) ** 2
    s2 = 13.0 / 12.0 * (v2 - 2.0 * v3 + v4) ** 2 + 0.25 * (v2 - v4) ** 2
    s3 = 13.0 / 12.0 * (v3 - 2.0 * v4 + v5) ** 2 + 0.25 * (3.0 * v3 - 4.0 * v4 + v5) ** 2
    m = max(v1 * v1, v2 * v2, v3 * v3, v4 * v4, v5 * v5)
    eps = 1e-6 * m + 1e-99
    a1 = 0.1 / (s1 + eps) ** 2
    a2 = 0.6 / (s2 + eps) ** 2
    a3 = 0.3 / (s3 + eps) ** 2
    p1 = v1 / 3.0 - 7.0 / 6.0 * v2 + 11.0 / 6.0 * v3
    p2 = -v2 / 6.0 + 5.0 / 6.0 * v3 + v4 / 3.0
    p3 = v3 / 3.0 + 5.0 / 6.0 * v4 - v5 / 6.0
    return (a1 * p1 + a2 * p2 + a3 * p3) / (a1 + a2 + a3)


@njit(cache=True, parallel=True)
def upwind_weno5(phi, dx, left, right):
    """Fifth-order WENO one-sided derivatives (Jiang and Peng 2000), three ghost cells each side."""
    A, Np, B = phi.shape
    N = Np - 6
    inv = 1.0 / dx
    for k in prange(A * N):
        a = k // N
        i = k - a * N + 3
        for b in range(B):
            d0 = (phi[a, i - 2, b] - phi[a, i - 3, b]) * inv
            d1 = (phi[a, i - 1, b] - phi[a, i - 2, b]) * inv
            d2 = (phi[a, i, b] - phi[a, i - 1, b]) * inv
            d3 = (phi[a, i + 1, b] - phi[a, i, b]) * inv
            d4 = (phi[a, i + 2, b] - phi[a, i + 1, b]) * inv
            d5 = (phi[a, i + 3, b] - phi[a, i + 2, b]) * inv
            left[a, i - 3, b] = _weno5(d0, d1, d2, d3, d4)
            right[a, i - 3, b] = _weno5(d5, d4, d3, d2, d1)


SCHEMES = {"first": upwind_first, "eno2": upwind_eno2, "weno5": upwind_weno5}
ORDER = {"first": 1, "eno2": 2, "weno5": 5}


def fill_ghosts(padded: np.ndarray, periodic) -> None:
    """Refresh the three ghost layers on every side of `padded` (grid shape + 6 per axis), in place.

    Periodic axes wrap; the others extrapolate linearly away from the zero level (as ToolboxLS does),
    so no spurious zero crossing appears at the boundary.
    """
    nd = padded.ndim
    for d in range(nd):
        n = padded.shape[d] - 2 * GHOST

        def sl(i, j=None):
            s = [slice(None)] * nd
            s[d] = slice(i, j) if j is not None else i
            return tuple(s)

        if periodic[d]:
            padded[sl(0, GHOST)] = padded[sl(n, n + GHOST)]
            padded[sl(n + GHOST, n + 2 * GHOST)] = padded[sl(GHOST, 2 * GHOST)]
        else:
            e, f = padded[sl(GHOST)], padded[sl(GHOST + 1)]
            slope = np.copysign(np.abs(e - f), e)
            for k in range(1, GHOST + 1):
                padded[sl(GHOST - k)] = e + k * slope
            e, f = padded[sl(n + GHOST - 1)], padded[sl(n + GHOST - 2)]
            slope = np.copysign(np.abs(e - f), e)
            for k in range(1, GHOST + 1):
                padded[sl(n + GHOST - 1 + k)] = e + k * slope
