"""The wrapped normal density WN(mu, sigma^2) on the circle (1/rad): numpy, compiled tables, curvature bound.

WN(d; sigma) = sum_k N(d + 2 pi k; 0, sigma^2), the normal density folded onto [-pi, pi); it integrates to one
over any interval of length 2 pi. The people models draw headings around a nominal direction from it.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .angles import TWO_PI, wrap_angle, wrap_angle_scalar


def wraps_needed(sigma: float) -> int:
    """Number W of 2 pi shifts on each side so sum_{k=-W..W} N(d + 2 pi k; 0, sigma^2) is exact to ~1e-17.

    The first omitted term is at least exp(-((2W + 1) pi)^2 / (2 sigma^2)), which is kept below e^-40.
    """
    sigma = float(sigma)
    return max(0, math.ceil((math.sqrt(80.0) * sigma / math.pi - 1.0) / 2.0))


@njit(cache=True)
def _wn_value(d, inv_two_var, norm, shift_factors, k, n_wraps):
    """WN density at an offset d already wrapped to [-pi, pi): exp(-(d + 2 pi j)^2 / (2 sigma^2)) summed over
    |j| <= n_wraps, written as e0 (1 + sum_j (r^j + r^-j) q_j) with r = exp(-4 pi d / (2 sigma^2)) and
    q_j = exp(-(2 pi j)^2 / (2 sigma^2)) = shift_factors[k, j] (two exponentials per value; wraps are used only
    for sigma > 0.35, where r cannot overflow)."""
    e0 = math.exp(-d * d * inv_two_var)
    if n_wraps == 0:
        return e0 * norm
    r = math.exp(-4.0 * math.pi * d * inv_two_var)
    r_inv = 1.0 / r
    total = 1.0
    rj = 1.0
    rj_inv = 1.0
    for j in range(1, n_wraps + 1):
        rj *= r
        rj_inv *= r_inv
        total += (rj + rj_inv) * shift_factors[k, j]
    return e0 * total * norm


@njit(cache=True)
def _shift_factors(inv, n_wraps):
    q = np.empty((inv.shape[0], n_wraps.max() + 1))
    for k in range(inv.shape[0]):
        for w in range(n_wraps.max() + 1):
            q[k, w] = math.exp(-(2.0 * math.pi * w) ** 2 * inv[k])
    return q


@njit(cache=True)
def wrapped_normal_table(headings, mu, sigma, n_wraps, out):
    """out[m, h, k] = WN(headings[h] - mu[m, k]; sigma[k]) (1/rad): the likelihood table of a Gaussian policy.

    n_wraps (K,) int64: the 2 pi shifts summed on each side for each sigma (see `wraps_needed`)."""
    n_m, n_k = mu.shape
    inv = 0.5 / (sigma * sigma)
    norm = 1.0 / (math.sqrt(2.0 * math.pi) * sigma)
    q = _shift_factors(inv, n_wraps)
    for m in range(n_m):
        for k in range(n_k):
            c = mu[m, k]
            for h in range(headings.shape[0]):
                d = wrap_angle_scalar(headings[h] - c)
                out[m, h, k] = _wn_value(d, inv[k], norm[k], q, k, n_wraps[k])


@njit(cache=True)
def wrapped_normal_pairs(headings, mu, sigma, n_wraps, out):
    """out[n, k] = WN(headings[n] - mu[n, k]; sigma[k]) (1/rad)."""
    n_n, n_k = mu.shape
    inv = 0.5 / (sigma * sigma)
    norm = 1.0 / (math.sqrt(2.0 * math.pi) * sigma)
    q = _shift_factors(inv, n_wraps)
    for n in range(n_n):
        for k in range(n_k):
            d = wrap_angle_scalar(headings[n] - mu[n, k])
            out[n, k] = _wn_value(d, inv[k], norm[k], q, k, n_wraps[k])


def wrapped_normal_pdf(diff, sigma, n_wraps: int | None = None) -> np.ndarray:
    """Density of the wrapped normal WN(0, sigma^2) at angular offsets.

    Parameters
    ----------
    diff : array_like
        Angular offsets, rad.
    sigma : float or array_like
        Standard deviation, rad, > 0; broadcasts against `diff` (a per-goal sigma on the last axis, say).
    n_wraps : int, optional
        Number of 2 pi shifts summed on each side; default `wraps_needed(max sigma)` (exact to ~1e-17).

    Returns
    -------
    numpy.ndarray
        The density, 1/rad, of the broadcast shape of `diff` and `sigma`.

    Notes
    -----
    Plain numpy; the models use the equivalent compiled kernels.
    """
    d = wrap_angle(diff)
    sigma = np.asarray(sigma, dtype=float)
    if n_wraps is None:
        n_wraps = wraps_needed(float(np.max(sigma)))
    inv_two_var = 0.5 / (sigma * sigma)
    total = np.exp(-(d * d) * inv_two_var)
    for k in range(1, n_wraps + 1):
        shift = TWO_PI * k
        total = total + np.exp(-((d + shift) ** 2) * inv_two_var) + np.exp(-((d - shift) ** 2) * inv_two_var)
    return total / (math.sqrt(TWO_PI) * sigma)


def wrapped_normal_curvature_bound(sigma: float) -> float:
    """An upper bound of |d^2/du^2 WN(u; 0, sigma^2)| over all u (1/rad^3), from the Fourier series

    WN(u) = (1/2 pi) (1 + 2 sum_n exp(-n^2 sigma^2 / 2) cos(n u)), so |WN''| <= (1/pi) sum_n n^2 exp(-n^2 sigma^2 / 2).
    """
    sigma = float(sigma)
    n = np.arange(1, math.ceil(12.0 / sigma) + 10, dtype=float)
    return float(np.sum(n * n * np.exp(-0.5 * (n * sigma) ** 2)) / math.pi) * (1.0 + 1e-9)
