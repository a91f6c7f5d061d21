"""Clamped cubic B-splines on [0, T]: knots, basis matrices and derivative control points.

A planar curve sigma(t) = sum_i B_i(t) P_i with n control points P (n, 2) is linear in P, so its values
and derivatives at fixed times are matrices times P; the NLP planner precomputes them once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline

DEGREE = 3


@dataclass(frozen=True)
class ClampedCubic:
    """The clamped cubic B-spline basis with `n_points` control points and uniform interior knots on [0, T] (s)."""

    n_points: int
    duration: float

    def __post_init__(self):
        if self.n_points < DEGREE + 1:
            raise ValueError(f"a clamped cubic needs at least 4 control points, got {self.n_points}")

    @property
    def knots(self) -> np.ndarray:
        """Knot vector (n_points + 4,) in seconds: 0 and T repeated four times, uniform in between."""
        inner = np.linspace(0.0, self.duration, self.n_points - DEGREE + 1)
        return np.concatenate([[0.0] * DEGREE, inner, [self.duration] * DEGREE])

    def basis(self, times, derivative: int = 0) -> np.ndarray:
        """Matrix (len(times), n_points): row k maps the control points to the `derivative`-th derivative at times[k].

        Units: position per control-point unit, divided by seconds**derivative.
        """
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        spline = BSpline(self.knots, np.eye(self.n_points), DEGREE, extrapolate=False)
        out = spline(t, nu=derivative) if derivative else spline(t)
        return np.nan_to_num(out)

    def derivative_points(self) -> np.ndarray:
        """Matrix D (n_points - 1, n_points): D @ P are the control points of sigma' (a clamped quadratic).

        Q_i = 3 (P_{i+1} - P_i) / (t_{i+4} - t_{i+1}); by the convex-hull property |sigma'(t)| <= max_i |Q_i|
        for every t in [0, T], so bounding |Q_i| bounds the speed between samples too.
        """
        k = self.knots
        n = self.n_points
        d = np.zeros((n - 1, n))
        for i in range(n - 1):
            scale = DEGREE / (k[i + DEGREE + 1] - k[i + 1])
            d[i, i], d[i, i + 1] = -scale, scale
        return d

    def fit(self, times, points, fixed_first: int = 0, fixed=None) -> np.ndarray:
        """Least-squares control points (n_points, 2) whose curve passes near `points` (len(times), 2) at `times`.

        The first `fixed_first` control points are held at `fixed` (fixed_first, 2); the rest are fitted.
        """
        a = self.basis(times)
        pts = np.asarray(points, dtype=float)
        if fixed_first:
            fixed = np.asarray(fixed, dtype=float).reshape(fixed_first, 2)
            rhs = pts - a[:, :fixed_first] @ fixed
            free, *_ = np.linalg.lstsq(a[:, fixed_first:], rhs, rcond=None)
            return np.vstack([fixed, free])
        sol, *_ = np.linalg.lstsq(a, pts, rcond=None)
        return sol
