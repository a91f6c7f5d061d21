"""The third-order splines of the spline planner (Bansal et al. 2019): path coefficients, the cubic time warp,
the speed and turn-rate check, the shortest feasible durations and the sampled positions, vectorised over
candidates. The formulas are in the `safeplan.planners.spline` module docstring; `ThirdOrderSplines` is a
mixin of `SplinePlanner` and needs its `robot`, `horizon`, `min_duration`, `_s` (the feasibility samples in
[0, 1]) and `_offsets` (the plan offsets, s)."""
from __future__ import annotations

import numpy as np

from .spline_cruise import straight_on


class ThirdOrderSplines:
    """The spline computations of `SplinePlanner` (a mixin; see the module docstring)."""

    @staticmethod
    def coefficients(waypoints, v0: float):
        """Path coefficients of the candidates to `waypoints`, in the robot's frame (start at the origin, heading 0).

        x(p) = a1 p^3 + b1 p^2 + c1 p and y(p) = a2 p^3 + b2 p^2 + c2 p (module docstring).

        Parameters
        ----------
        waypoints : numpy.ndarray of float, shape (M, 3)
            (x, y, heading) of each waypoint in the robot's frame (m, m, rad).
        v0 : float
            The start speed (m/s).

        Returns
        -------
        coef : tuple of numpy.ndarray
            (a1, b1, c1, a2, b2, c2), each of shape (M,); c2 = 0.
        f : numpy.ndarray of float, shape (M,)
            f = v0 + |(x, y)| of each waypoint.
        """
        xg, yg, thg = waypoints[:, 0], waypoints[:, 1], waypoints[:, 2]
        f = v0 + np.hypot(xg, yg)
        c1 = f
        a1 = f * np.cos(thg) - 2 * xg + c1
        b1 = 3 * xg - f * np.cos(thg) - 2 * c1
        a2 = f * np.sin(thg) - 2 * yg
        b2 = 3 * yg - f * np.sin(thg)
        return (a1, b1, c1, a2, b2, np.zeros_like(f)), f

    @staticmethod
    def _warp(s, c3, e3=0.0):
        """p(s) and dp/ds for a warp with p'(0) = c3 and p'(1) = e3 = t_f v_end / f: a3 = c3 + e3 - 2,
        b3 = 3 - 2 c3 - e3 (s (..., S), c3 and e3 (..., 1))."""
        a3, b3 = c3 + e3 - 2.0, 3.0 - 2.0 * c3 - e3
        return ((a3 * s + b3) * s + c3) * s, (3 * a3 * s + 2 * b3) * s + c3

    @staticmethod
    def _end_speed(v_end, f):
        """The end speeds (M,) (zeros for None)."""
        return np.zeros_like(f) if v_end is None else np.broadcast_to(np.asarray(v_end, dtype=float), f.shape)

    def _limits_ratio(self, coef, f, v0: float, duration, v_end=None):
        """max over s of (speed / v_max, |omega| / omega_max) for each candidate at the given durations (M,)."""
        a1, b1, c1, a2, b2, c2 = (c[:, None] for c in coef)
        t = duration[:, None]
        c3 = t * v0 / f[:, None]
        p, dp = self._warp(self._s[None, :], c3, t * self._end_speed(v_end, f)[:, None] / f[:, None])
        xp = (3 * a1 * p + 2 * b1) * p + c1
        yp = (3 * a2 * p + 2 * b2) * p + c2
        xpp = 6 * a1 * p + 2 * b1
        ypp = 6 * a2 * p + 2 * b2
        norm2 = xp * xp + yp * yp
        speed = np.sqrt(norm2) * dp / t
        omega = (xp * ypp - yp * xpp) / np.maximum(norm2, 1e-12) * dp / t
        backwards = np.any(dp < -1e-9, axis=1)
        return np.max(speed, axis=1) / self.robot.v_max, np.max(np.abs(omega), axis=1) / self.robot.omega_max, \
            backwards

    def feasible(self, coef, f, v0: float, duration, tol: float = 1e-3, v_end=None) -> np.ndarray:
        """Whether each candidate respects v_max and omega_max at the feasibility samples with the given durations,
        its time warp runs forward (c3 <= 3) and it fits in the horizon.

        Parameters
        ----------
        coef : tuple of numpy.ndarray
            The path coefficients (a1, b1, c1, a2, b2, c2), each of shape (M,), from `coefficients`.
        f : numpy.ndarray of float, shape (M,)
            f = v0 + |waypoint|, from `coefficients`.
        v0 : float
            The start speed (m/s).
        duration : numpy.ndarray of float, shape (M,)
            The durations t_f (s).
        tol : float, optional
            Relative tolerance on the speed and turn-rate limits, default 1e-3.
        v_end : numpy.ndarray of float, shape (M,), or None, optional
            The speeds (m/s) at the waypoints; None (default): 0.

        Returns
        -------
        numpy.ndarray of bool, shape (M,)
            True for the feasible candidates.
        """
        rv, rw, backwards = self._limits_ratio(coef, f, v0, duration, v_end)
        ok = (rv <= 1.0 + tol) & (rw <= 1.0 + tol) & ~backwards & (duration <= self.horizon + 1e-9)
        return ok & (duration * v0 / f <= 3.0)

    def durations(self, coef, f, v0: float, steps: int = 6, v_end=None) -> np.ndarray:
        """Shortest feasible duration t_f in [min_duration, horizon] s of each candidate, inf where none.

        Speed and turn rate fall as t_f grows (the start speed v0 is held exactly), so a vectorised bisection
        on t_f finds the shortest feasible one to within (horizon - min_duration) / 2**steps (rounded up).

        Parameters
        ----------
        coef : tuple of numpy.ndarray
            The path coefficients (a1, b1, c1, a2, b2, c2), each of shape (M,), from `coefficients`.
        f : numpy.ndarray of float, shape (M,)
            f = v0 + |waypoint|, from `coefficients`.
        v0 : float
            The start speed (m/s).
        steps : int, optional
            Bisection steps, default 6.
        v_end : numpy.ndarray of float, shape (M,), or None, optional
            The speeds (m/s) at the waypoints; None (default): 0.

        Returns
        -------
        numpy.ndarray of float, shape (M,)
            The durations (s); inf for candidates feasible at no duration up to the horizon.
        """
        lo = np.full(len(f), min(self.min_duration, self.horizon))
        hi = np.full(len(f), self.horizon)
        ok_hi = self.feasible(coef, f, v0, hi, v_end=v_end)
        ok_lo = self.feasible(coef, f, v0, lo, v_end=v_end)
        for _ in range(steps):
            mid = (lo + hi) / 2
            ok = self.feasible(coef, f, v0, mid, v_end=v_end)
            hi = np.where(ok, mid, hi)
            lo = np.where(ok, lo, mid)
        out = np.where(ok_lo, lo, hi)
        return np.where(ok_hi | ok_lo, out, np.inf)

    def positions(self, coef, f, v0: float, duration, v_end=None) -> np.ndarray:
        """Robot-frame positions of each candidate at the plan offsets 0, dt, ..., horizon; after t_f the robot
        stands at the waypoint (v_end 0) or drives straight on along its heading at v_end (`spline_cruise`).

        Parameters
        ----------
        coef : tuple of numpy.ndarray
            The path coefficients (a1, b1, c1, a2, b2, c2), each of shape (M,), from `coefficients`.
        f : numpy.ndarray of float, shape (M,)
            f = v0 + |waypoint|, from `coefficients`.
        v0 : float
            The start speed (m/s).
        duration : numpy.ndarray of float, shape (M,)
            The durations t_f (s).
        v_end : numpy.ndarray of float, shape (M,), or None, optional
            The speeds (m/s) at the waypoints; None (default): 0.

        Returns
        -------
        numpy.ndarray of float, shape (M, N+1, 2)
            Positions (m) in the robot's frame, N = horizon / dt.
        """
        a1, b1, c1, a2, b2, c2 = (c[:, None] for c in coef)
        t = duration[:, None]
        ve = self._end_speed(v_end, f)
        s = np.minimum(self._offsets[None, :] / t, 1.0)
        p, _ = self._warp(s, t * v0 / f[:, None], t * ve[:, None] / f[:, None])
        x = ((a1 * p + b1) * p + c1) * p
        y = ((a2 * p + b2) * p + c2) * p
        out = np.stack([x, y], axis=-1)
        if v_end is None or not np.any(ve > 0):
            return out
        end_xy = np.column_stack([a1[:, 0] + b1[:, 0] + c1[:, 0], a2[:, 0] + b2[:, 0] + c2[:, 0]])
        tangent = np.column_stack([3 * a1[:, 0] + 2 * b1[:, 0] + c1[:, 0], 3 * a2[:, 0] + 2 * b2[:, 0] + c2[:, 0]])
        tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)[:, None]
        beyond = self._offsets[None, :] > t
        return np.where(beyond[..., None], straight_on(end_xy, tangent, ve, self._offsets, duration), out)
