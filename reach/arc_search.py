"""The root finding and maximisation behind the allowed arcs of `reach.controls`, vectorised over cells.

`_bisect` refines a crossing of δ to a tolerance and returns the bracket end *outside* the allowed set, so that
arcs built from it are never too small; `_golden_max` finds the maximum of the density on an interval;
`_peak_candidates` and `_hidden_peaks` find arcs narrower than a heading sample (from the model's curvature bound,
or its modes); `_root1` is the one-cell root finder (brentq when it brackets a sign change).
"""
from __future__ import annotations

import math

import numpy as np

from .angles import wrap_angle
from .cell_densities import _CellDensities

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def _golden_max(dens: _CellDensities, rows, lo, hi, iters: int = 40):
    """Vectorised golden-section search for the maximum of g on [lo, hi] per item; returns (argmax, max)."""
    a, b = lo.copy(), hi.copy()
    c = b - GOLDEN * (b - a)
    d = a + GOLDEN * (b - a)
    fc, fd = dens.at(rows, c), dens.at(rows, d)
    for _ in range(iters):
        left = fc >= fd  # the maximum lies in [a, d]
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new_c = np.where(left, b - GOLDEN * (b - a), d)
        new_d = np.where(left, c, a + GOLDEN * (b - a))
        new_fc_needed = left
        x_new = np.where(new_fc_needed, new_c, new_d)
        f_new = dens.at(rows, x_new)
        fc, fd = np.where(left, f_new, fd), np.where(left, fc, f_new)
        c, d = new_c, new_d
    # the best point seen among the final bracket and its ends
    cand_x = np.stack([c, d, lo, hi], axis=1)
    cand_f = np.stack([fc, fd, dens.at(rows, lo), dens.at(rows, hi)], axis=1)
    k = np.argmax(cand_f, axis=1)
    idx = np.arange(len(rows))
    return cand_x[idx, k], cand_f[idx, k]


def _bisect(dens: _CellDensities, rows, lo, hi, lo_allowed, tol: float, max_iter: int = 100):
    """Vectorised bracketing root finder (Illinois regula falsi) for the boundary of {g >= 0} in [lo, hi].

    `lo_allowed` says which end is inside the set. The bracket always holds the boundary and shrinks below
    `tol` radians (a bisection step is forced whenever the false-position steps stall); returns the bracket
    end on the *outside* of the set, so arcs built from it are never too small.
    """
    a, b = np.array(lo, dtype=float), np.array(hi, dtype=float)
    if len(a) == 0:
        return a
    fa, fb = dens.at(rows, a), dens.at(rows, b)
    inside_a = np.asarray(lo_allowed, dtype=bool).copy()
    last = np.zeros(len(a), dtype=np.int8)  # which end moved last: -1 a, +1 b
    todo = np.nonzero(b - a > tol)[0]
    for it in range(max_iter):
        if len(todo) == 0:
            break
        aa, bb, ffa, ffb = a[todo], b[todo], fa[todo], fb[todo]
        denom = ffb - ffa
        with np.errstate(divide="ignore", invalid="ignore"):
            c = bb - ffb * (bb - aa) / denom
        bad = ~np.isfinite(c) | (c <= aa) | (c >= bb)
        c = np.where(bad, 0.5 * (aa + bb), c)
        fc = dens.at(rows[todo], c)
        same_as_a = (fc >= 0) == inside_a[todo]
        # move the end on c's side; Illinois: halve the other end's value when the same end moves twice
        lt = last[todo]
        a[todo] = np.where(same_as_a, c, aa)
        fa[todo] = np.where(same_as_a, fc, np.where(lt == 1, 0.5 * ffa, ffa))
        b[todo] = np.where(same_as_a, bb, c)
        fb[todo] = np.where(same_as_a, np.where(lt == -1, 0.5 * ffb, ffb), fc)
        last[todo] = np.where(same_as_a, -1, 1)
        todo = todo[(b[todo] - a[todo]) > tol]
    return np.where(inside_a, b, a)


def _brentq():
    """scipy.optimize.brentq, imported on first use (scipy.optimize takes about 0.5 s to import)."""
    from scipy.optimize import brentq
    return brentq


def _peak_candidates(dens: _CellDensities, theta, g, spacing_to_peak: float):
    """Samples (m, j) near which a maximum of g >= 0 may hide between samples, and the search half-width.

    With a curvature bound M2, a maximum p >= 0 lies within `spacing_to_peak` of a sample whose value is at least
    -M2 spacing^2 / 2: those samples (below zero) are the candidates. Without a bound: discrete local maxima below
    zero, and the samples nearest to the model's mode headings.
    """
    below = g < 0
    if dens.curvature is not None:
        drop = 0.5 * dens.curvature[:, None] * spacing_to_peak ** 2 * (1 + 1e-6) + 1e-14
        cm, cj = np.nonzero(below & (g >= -drop))
        return cm, cj
    left, right = np.roll(g, 1, axis=1), np.roll(g, -1, axis=1)
    local_max = below & (g > left) & (g >= right)
    cand = set(zip(*np.nonzero(local_max)))
    if dens.hints is not None:
        h = theta[1] - theta[0]
        hm, hk = np.nonzero(np.isfinite(dens.hints))
        j = np.mod(np.round((wrap_angle(dens.hints[hm, hk]) - theta[0]) / h).astype(int), len(theta))
        for m, jj in zip(hm, j):
            if below[m, jj]:
                cand.add((m, jj))
    if not cand:
        return np.empty(0, int), np.empty(0, int)
    arr = np.array(sorted(cand))
    return arr[:, 0], arr[:, 1]


def _hidden_peaks(dens: _CellDensities, theta, g, tol: float, use_brentq: bool):
    """Arcs around maxima >= 0 hiding between samples: arrays (cells, starts, ends) (possibly overlapping the
    sampled arcs, which the caller merges)."""
    h = theta[1] - theta[0]
    half_width = h / 2 if dens.curvature is not None else h
    cm, cj = _peak_candidates(dens, theta, g, h / 2)
    empty = (np.empty(0, int), np.empty(0), np.empty(0))
    if len(cm) == 0:
        return empty
    p, fp = _golden_max(dens, cm, theta[cj] - half_width, theta[cj] + half_width)
    found = fp >= 0
    if not found.any():
        return empty
    cm, p = cm[found], p[found]
    # the arc around p ends between p and the samples on either side of it; a side whose sample is inside
    # the set joins a sampled arc, and the arc is extended to that sample (the caller's union merges them)
    left = theta[0] + h * np.floor((p - theta[0]) / h)
    right = left + h
    left, right = np.minimum(left, p), np.maximum(right, p)
    left_in, right_in = dens.at(cm, left) >= 0, dens.at(cm, right) >= 0
    if use_brentq:
        s = np.array([_root1(dens, m, a, b, tol, True, False) for m, a, b in zip(cm, left, p)])
        e = np.array([_root1(dens, m, a, b, tol, True, True) for m, a, b in zip(cm, p, right)])
    else:
        s = _bisect(dens, cm, left, p, np.zeros(len(cm), bool), tol)
        e = _bisect(dens, cm, p, right, np.ones(len(cm), bool), tol)
    s = np.where(left_in, left, s)
    e = np.where(right_in, right, e)
    return cm, s, e


def _root1(dens, m, a, b, tol, use_brentq, lo_allowed):
    """One boundary of {g >= 0} in [a, b] for cell m (brentq if it brackets a sign change, else bisection)."""
    rows = np.array([m])
    if use_brentq:
        fa = float(dens.at(rows, np.array([a]))[0])
        fb = float(dens.at(rows, np.array([b]))[0])
        if np.sign(fa) != np.sign(fb) and fa != 0 and fb != 0:
            return _brentq()(lambda u: float(dens.at(rows, np.array([u]))[0]), a, b, xtol=tol * 1e-2,
                          rtol=4 * np.finfo(float).eps)
    return float(_bisect(dens, rows, np.array([a]), np.array([b]), np.array([lo_allowed]), tol)[0])
