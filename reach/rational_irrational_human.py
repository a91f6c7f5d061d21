"""A person who is either rational (heading ~ WN(u*, sigma^2) around a nominal heading or a goal, λ = 0) or
irrational (heading uniform, λ = 1), optionally walking at any speed of a band [min_speed, speed]."""
from __future__ import annotations

import math

import numpy as np

from .angles import UNIFORM_DENSITY, wrap_angle
from .errors import ModelError
from .human_model import AT_GOAL_TOLERANCE, HumanModel
from .model_inputs import as_headings, as_paired, as_positions, check_positive
from .wrapped_normal import (
    wrapped_normal_curvature_bound,
    wrapped_normal_pairs,
    wrapped_normal_table,
    wraps_needed,
)


class RationalIrrationalHuman(HumanModel):
    """λ = 0 "rational": heading ~ WN(u*, sigma^2); λ = 1 "irrational": heading uniform, 1/(2 pi).

    Parameters
    ----------
    sigma : float
        Standard deviation of the rational heading around u*, rad, > 0.
    speed : float
        Walking speed, m/s, > 0.
    nominal_heading : float
        The fixed nominal heading u*, rad (used when no `goal` is given).
    goal : array_like, shape (2,), optional
        A goal (gx, gy), m: u* is then the direction from x toward it (uniform at the goal itself).
    min_speed : float, optional
        The lowest walking speed, m/s, in [0, speed]: the person walks at any speed in [min_speed, speed] (a
        speed band). Default None: one speed, `speed`.

    Raises
    ------
    ModelError
        When `sigma` or `speed` is not a positive scalar, `min_speed` is not in [0, speed], or `goal` /
        `nominal_heading` is not finite.

    Notes
    -----
    Belief order: (P(λ=0), P(λ=1)); `labels` is ("rational", "irrational"). The heading densities do not depend
    on the speed: the band changes only how far the person gets, never which headings are likely.
    """

    def __init__(self, sigma: float = 0.1, speed: float = 0.6, nominal_heading: float = 0.0, goal=None,
                 min_speed: float | None = None):
        if np.ndim(sigma) != 0:
            raise ModelError(f"sigma must be a scalar, got {sigma!r}")
        self.sigma = float(check_positive("sigma", sigma))
        self.speed = float(check_positive("speed", speed))
        if min_speed is not None:
            if isinstance(min_speed, bool) or np.ndim(min_speed) != 0 or not np.isfinite(min_speed) \
                    or not 0.0 <= float(min_speed) <= self.speed:
                raise ModelError(f"min_speed must be a speed in [0, speed = {self.speed:g}] m/s, got {min_speed!r}")
            self._min_speed = float(min_speed)
        if goal is not None:
            g = np.asarray(goal, dtype=float)
            if g.shape != (2,) or not np.all(np.isfinite(g)):
                raise ModelError(f"goal must be a finite (gx, gy), got {goal!r}")
            self.goal = g
            self.nominal_heading = None
        else:
            if np.ndim(nominal_heading) != 0 or not np.isfinite(nominal_heading):
                raise ModelError(f"nominal_heading must be a finite angle, got {nominal_heading!r}")
            self.goal = None
            self.nominal_heading = float(nominal_heading)
        self.n_lambda = 2
        self.labels = ("rational", "irrational")
        self.min_angular_scale = self.sigma
        self._n_wraps = np.array([wraps_needed(self.sigma)], dtype=np.int64)

    def __repr__(self):
        where = f"goal={self.goal.tolist()}" if self.goal is not None else f"nominal_heading={self.nominal_heading:g}"
        band = f", min_speed={self.min_speed:g}" if self.min_speed < self.speed else ""
        return f"RationalIrrationalHuman(sigma={self.sigma:g}, speed={self.speed:g}{band}, {where})"

    def with_speeds(self, min_speed: float | None, speed: float) -> RationalIrrationalHuman:
        """A copy with the speed band [min_speed, speed] (m/s; min_speed None: one speed), same headings.

        Parameters
        ----------
        min_speed : float or None
            The lowest walking speed, m/s, in [0, speed].
        speed : float
            The top walking speed, m/s, > 0.

        Returns
        -------
        RationalIrrationalHuman
            The same sigma and nominal heading (or goal), the new speeds.
        """
        if self.goal is not None:
            return RationalIrrationalHuman(self.sigma, speed, goal=self.goal, min_speed=min_speed)
        return RationalIrrationalHuman(self.sigma, speed, self.nominal_heading, min_speed=min_speed)

    def _nominal(self, pos: np.ndarray):
        """Nominal heading (M,) and a mask (M,) of positions where it is undefined (on the goal)."""
        if self.goal is None:
            return np.full(len(pos), self.nominal_heading), np.zeros(len(pos), dtype=bool)
        dx = self.goal[0] - pos[:, 0]
        dy = self.goal[1] - pos[:, 1]
        return np.arctan2(dy, dx), np.hypot(dx, dy) <= AT_GOAL_TOLERANCE

    def likelihood(self, headings, positions) -> np.ndarray:
        """P(u | x; λ) for every heading and position, 1/rad.

        Parameters, units and shapes as in `HumanModel.likelihood`.
        """
        h = as_headings(headings)
        pos = as_positions(positions)
        mu, undefined = self._nominal(pos)
        out = np.empty((len(pos), len(h), 2))
        rational = np.empty((len(pos), len(h), 1))
        wrapped_normal_table(h, mu.reshape(-1, 1), np.array([self.sigma]), self._n_wraps, rational)
        out[..., 0] = np.where(undefined[:, None], UNIFORM_DENSITY, rational[..., 0])
        out[..., 1] = UNIFORM_DENSITY
        return out

    def likelihood_at(self, headings, positions) -> np.ndarray:
        """P(u_n | x_n; λ) for paired headings and positions, 1/rad.

        Parameters, units and shapes as in `HumanModel.likelihood_at`.
        """
        h, pos = as_paired(headings, positions)
        mu, undefined = self._nominal(pos)
        out = np.empty((len(h), 2))
        rational = np.empty((len(h), 1))
        wrapped_normal_pairs(h, mu.reshape(-1, 1), np.array([self.sigma]), self._n_wraps, rational)
        out[:, 0] = np.where(undefined, UNIFORM_DENSITY, rational[:, 0])
        out[:, 1] = UNIFORM_DENSITY
        return out

    def curvature_bounds(self):
        """Per λ, an upper bound of |d^2 P(u|x;λ) / du^2| over all u and x.

        Parameters, units and shapes as in `HumanModel.curvature_bounds`.
        """
        return np.array([wrapped_normal_curvature_bound(self.sigma), 0.0])

    def mean_headings(self, positions) -> np.ndarray:
        """The mode heading of each λ at each position.

        Parameters, units and shapes as in `HumanModel.mean_headings`.
        """
        mu, undefined = self._nominal(as_positions(positions))
        return np.stack([np.where(undefined, np.nan, mu), np.full(len(mu), np.nan)], axis=1)

    def sample_headings(self, positions, lams, rng) -> np.ndarray:
        """One heading drawn from P(. | x_n; λ_n) for each path.

        Parameters, units and shapes as in `HumanModel.sample_headings`.
        """
        pos = as_positions(positions)
        lam = self._check_lambdas(lams, len(pos))
        mu, undefined = self._nominal(pos)
        rational = mu + self.sigma * rng.standard_normal(len(pos))
        uniform = rng.uniform(-math.pi, math.pi, len(pos))
        return wrap_angle(np.where((lam == 0) & ~undefined, rational, uniform))
