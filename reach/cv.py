"""The constant-velocity baseline: the person keeps the velocity of the last observed displacement.

The predicted set at time t is the disk of radius `radius` (m) around x + v (t - t0), x the measured position
at t0 and v the velocity (m/s) estimated from the last displacement. With `radius` small and a conformal
margin per look-ahead (`reach.calibrate(..., predictor="cv")`) this is the standard strong baseline for
pedestrian prediction: its calibrated set is a disk of radius radius + q_k around the extrapolated position.
"""
from __future__ import annotations

import numpy as np

from .bafrs_inputs import _check_position, _check_times
from .errors import ModelError
from .occupancy import Occupancy
from .predictor import Predictor
from .reach_disk import reach_disk


class ConstantVelocityPredictor(Predictor):
    """Disks of radius `radius` (m) around the constant-velocity extrapolation x + v (t - t0).

    `predict(position, belief, times, velocity=(vx, vy))`: the belief is ignored; the velocity (m/s) is the
    last observed displacement over its duration (`reach.OnlinePredictor` passes it; zero if omitted, e.g.
    after a single observation).

    Parameters
    ----------
    radius : float, optional
        The disk radius (m), finite and positive; default 0.1.

    Raises
    ------
    ModelError
        When `radius` is not a finite positive distance.
    """

    kind = "cv"
    uses_velocity = True

    def __init__(self, radius: float = 0.1):
        if not (np.isfinite(radius) and radius > 0):
            raise ModelError(f"radius must be a finite positive distance (m), got {radius!r}")
        self.radius = float(radius)
        self.last_timing = {}

    def centers(self, position, times, velocity=None) -> np.ndarray:
        """The extrapolated positions x + v (t - t0).

        Parameters
        ----------
        position : array_like of float, shape (2,)
            The measured position x (m) at t0 = times[0].
        times : array_like of float, shape (T,)
            Absolute prediction times (s), at least two, strictly increasing.
        velocity : array_like of float, shape (2,), or None, optional
            The velocity v (m/s); None (default) is zero.

        Returns
        -------
        numpy.ndarray of float, shape (T, 2)
            The positions (m).

        Raises
        ------
        ModelError
            For a malformed position, times or velocity.
        """
        x = _check_position(position)
        t = _check_times(times)
        v = np.zeros(2) if velocity is None else np.asarray(velocity, dtype=float).reshape(-1)
        if v.shape != (2,) or not np.all(np.isfinite(v)):
            raise ModelError(f"velocity must be two finite components (m/s), got {velocity!r}")
        return x[None, :] + (t - t[0])[:, None] * v[None, :]

    def predict(self, position, belief=None, times=None, velocity=None) -> Occupancy:
        """Disks of radius `radius` around the extrapolated positions at the absolute `times` (s).

        Parameters
        ----------
        position : array_like of float, shape (2,)
            The measured position (m) at times[0].
        belief : array_like or None, optional
            Ignored (the interface's belief).
        times : array_like of float, shape (T,)
            Absolute prediction times (s), at least two, strictly increasing.
        velocity : array_like of float, shape (2,), or None, optional
            The velocity (m/s); None (default) is zero.

        Returns
        -------
        reach.Occupancy
            The disks (`reach.reach_disk`, which contain the exact disk) at `times`.

        Raises
        ------
        ModelError
            For a malformed position, times or velocity.
        """
        c = self.centers(position, times, velocity)
        return Occupancy(np.asarray(times, dtype=float).reshape(-1), [reach_disk(p, self.radius) for p in c])

    def __repr__(self):
        return f"ConstantVelocityPredictor(radius={self.radius:g})"
