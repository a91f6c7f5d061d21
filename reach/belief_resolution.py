"""The belief-resolution allowance of the BA-FRS: the halved-resolution estimate and the worst-model bound.

On a belief grid of spacing db the BA-FRS's (x, y) projection converges from below, at about first order: the
thin, contracting slab of beliefs is eroded by the scheme, and the set falls short of the converged one. Two
allowances cover that shortfall (docs/guide/bafrs_numerics.md, "The belief resolution");
``belief_estimate="least"``, the default of `reach.BAFRSPredictor` for two hypotheses
(`reach.bafrs_defaults.default_belief_estimate`), takes the smaller of the two at each time:

- ``"halved"``: a second solve at half the belief resolution. With a
  first-order lag L(db) = C db, the finer set sticks out of the coarser one by D = L(r db) - L(db) = (r - 1) L(db)
  (r: the ratio of the spacings, 2), so D / (r - 1) estimates the finer set's own lag; `halved_allowance` grows the
  set by `HALVED_SAFETY` times it (the running maximum over the times so far). The factor covers the ratios of the
  lag behind a 161-cell reference (plus that reference's own last refinement step) to the estimate measured by
  benchmarks/study_bafrs_resolution.py where the lag dominates (the two-goal model at priors 0.5-0.9: at most 2.3);
  where the reference's own step dominates (up to 8.7 on the observed-heading model) the one-cell xy margin covers
  the rest: no configuration of the study misses the reference.
- ``"bound"``: `belief_allowance`, a worst-model bound 1.5 x 4.5 x v (t - t0) x db x (belief rate) from the
  largest rate the same study measured, whatever the case's actual lag.
"""
from __future__ import annotations

import numpy as np
import shapely

from .grid import Grid

#: The lag of the set per (m/s of top speed x s since the measurement x belief spacing x 1/s of belief rate).
BELIEF_LAG_RATE = 4.5
#: The factor by which the bound exceeds the measured lag.
BELIEF_SAFETY = 1.5
#: The factor by which the halved-resolution allowance exceeds its first-order estimate of the lag.
HALVED_SAFETY = 2.5
#: The fewest points per belief axis of the halved solve: a grid of fewer than 2 * 11 - 1 = 21 points uses the bound.
HALVED_MIN_CELLS = 11
#: The belief-resolution allowances of `reach.BAFRSPredictor(belief_estimate=...)`.
BELIEF_ESTIMATES = ("least", "halved", "bound")

__all__ = ["BELIEF_ESTIMATES", "BELIEF_LAG_RATE", "BELIEF_SAFETY", "HALVED_MIN_CELLS", "HALVED_SAFETY",
           "belief_allowance", "halved_allowance", "halved_belief_grid", "sticks_out"]


def belief_allowance(speed: float, elapsed, belief_spacing: float, gamma: float = 1.0,
                     rate: float = BELIEF_LAG_RATE) -> np.ndarray:
    """The worst-model outward allowance (m) for the belief resolution of a BA-FRS at the given times.

    Parameters
    ----------
    speed : float
        The person's top speed, m/s.
    elapsed : array_like, shape (T,)
        Times since the measurement, s (negative values count as 0).
    belief_spacing : float
        Spacing of the belief axes, probability (1 / (belief_cells - 1) on the automatic window).
    gamma : float
        The rate at which the belief moves, 1/s: the observation rate γ plus the rate of an intrinsic change. The
        allowance is proportional to it (measured: the lag at γ = 0.25 and 0.5 / s is 0.11-0.38 times the lag at
        1 / s, at 2 / s 0.85-1.16 times), and zero for a belief that does not move.
    rate : float
        The lag of the set per (m/s x s x belief spacing), dimensionless; default `BELIEF_LAG_RATE`.

    Returns
    -------
    numpy.ndarray, shape (T,)
        BELIEF_SAFETY * rate * speed * elapsed * belief_spacing * gamma (gamma in 1/s), m: zero at the
        measurement, growing linearly with the time since it.
    """
    el = np.maximum(np.asarray(elapsed, dtype=float), 0.0)
    return BELIEF_SAFETY * float(rate) * float(speed) * el * float(belief_spacing) * max(float(gamma), 0.0)


def halved_belief_grid(grid: Grid):
    """The grid of the halved-resolution solve: the same (x, y) axes, every belief axis with half the points.

    Parameters
    ----------
    grid : Grid
        A BA-FRS grid (x, y, P_1..P_{K-1}), K >= 2.

    Returns
    -------
    (Grid, float) or None
        The grid whose belief axes have (n - 1) // 2 + 1 points (n: the points of the axis), and the smallest
        ratio of its belief spacing to the given grid's (2 for an odd n); None when an axis would have fewer than
        `HALVED_MIN_CELLS` points.
    """
    coarse = tuple(int(n - 1) // 2 + 1 for n in grid.shape[2:])
    if not coarse or min(coarse) < HALVED_MIN_CELLS:
        return None
    ratio = min((n - 1) / (c - 1) for n, c in zip(grid.shape[2:], coarse))
    return Grid(grid.lo, grid.hi, tuple(grid.shape[:2]) + coarse, grid.periodic), float(ratio)


def sticks_out(geom, other) -> float:
    """How far (m) the boundary of `geom` reaches outside `other`: the largest distance of its vertices to it.

    Parameters
    ----------
    geom, other : shapely.geometry.base.BaseGeometry
        Polygonal sets (m).

    Returns
    -------
    float
        0 when every vertex of `geom` is in `other` (or `geom` is empty); inf when `other` is empty and `geom`
        is not.
    """
    if geom.is_empty:
        return 0.0
    if other.is_empty:
        return float("inf")
    geoms = getattr(geom, "geoms", [geom])
    pts = np.vstack([np.asarray(g.exterior.coords) for g in geoms])
    return float(shapely.distance(other, shapely.points(pts)).max())


def halved_allowance(fine_sets, coarse_sets, spacing_ratio: float, fallback, safety: float = HALVED_SAFETY):
    """The outward allowance (m) for the belief resolution from a solve at half the belief resolution.

    At each time, D = how far the finer raw set sticks out of the coarser one (`sticks_out`); the allowance is
    `safety` * D / (spacing_ratio - 1) (the first-order Richardson estimate of the finer set's lag), as a running
    maximum over the times so far. Where the coarser set is empty and the finer one is not, `fallback` is used.

    Parameters
    ----------
    fine_sets, coarse_sets : sequence of shapely geometries, length T
        The raw (margin 0) (x, y) sets of the prediction and of the halved solve at the same times, m (best both
        clipped to the exact reach disk: only reachable positions count).
    spacing_ratio : float
        The coarser belief spacing over the finer one, > 1 (2 for `halved_belief_grid` with an odd count).
    fallback : array_like, shape (T,)
        The allowance (m) to use at a time where the estimate is undefined (e.g. `belief_allowance`).
    safety : float
        The factor on the estimate, default `HALVED_SAFETY`.

    Returns
    -------
    numpy.ndarray, shape (T,)
        The allowance at each time, m: zero at the first time (the measurement), non-decreasing.
    """
    fallback = np.broadcast_to(np.asarray(fallback, dtype=float), (len(fine_sets),))
    gap = np.array([sticks_out(f, c) for f, c in zip(fine_sets, coarse_sets)], dtype=float)
    est = float(safety) * gap / (float(spacing_ratio) - 1.0)
    est = np.where(np.isfinite(est), est, fallback)
    est[0] = 0.0
    return np.maximum.accumulate(est)
