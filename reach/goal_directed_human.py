"""A person walking to one of K goals: λ = i is "walking to goal i", the heading ~ WN(direction to goal i, sigma_i^2)."""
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


class GoalDirectedHuman(HumanModel):
    """λ is one of K >= 2 goals; the heading is drawn from WN(mu_i(x), sigma_i^2), mu_i = atan2(g_i - x).

    Parameters
    ----------
    goals : array_like, shape (K, 2)
        The K >= 2 distinct goals, m; hypothesis λ = i is "walking to goals[i]".
    speed : float
        Walking speed, m/s, > 0.
    sigma : float or array_like, shape (K,)
        Standard deviation of the heading around the direction to the goal, rad, > 0: one for all goals or
        one per goal.

    Raises
    ------
    ModelError
        When the goals are not K >= 2 distinct finite points, or `speed` or `sigma` is not positive.

    Notes
    -----
    At a position on a goal (closer than 1e-9 m) the direction to it is undefined and that goal's heading
    density is uniform, 1/(2 pi) (the person has arrived and may turn any way); `mean_headings` gives nan
    there. `labels` names each goal; `min_angular_scale` is the smallest sigma.
    """

    def __init__(self, goals, speed: float = 0.6, sigma=math.pi / 4):
        try:
            goals_arr = np.asarray(goals, dtype=float)
        except (TypeError, ValueError):
            raise ModelError(f"goals must be numbers of shape (K, 2), got {goals!r}") from None
        if goals_arr.ndim != 2 or goals_arr.shape[1] != 2:
            raise ModelError(f"goals must have shape (K, 2), got shape {np.shape(goals)}")
        if len(goals_arr) < 2:
            raise ModelError(f"a goal-directed model needs at least two goals, got {len(goals_arr)}")
        if not np.all(np.isfinite(goals_arr)):
            raise ModelError(f"goals must be finite, got {goals!r}")
        gap = np.hypot(*(goals_arr[:, None, :] - goals_arr[None, :, :]).transpose(2, 0, 1))
        i, j = np.nonzero(np.triu(gap <= AT_GOAL_TOLERANCE, k=1))
        if len(i):
            raise ModelError(f"goals {i[0]} and {j[0]} are the same point {goals_arr[i[0]].tolist()}: two hypotheses "
                             f"no observation can tell apart; give distinct goals")
        self.goals = goals_arr
        self.speed = float(check_positive("speed", speed))
        sig = check_positive("sigma", sigma)
        if sig.ndim > 1 or (sig.ndim == 1 and sig.shape[0] not in (1, len(goals_arr))):
            raise ModelError(f"sigma must be a scalar or one value per goal ({len(goals_arr)}), got {sigma!r}")
        self.sigma = np.broadcast_to(sig.reshape(-1), (len(goals_arr),)).copy()
        self.n_lambda = len(goals_arr)
        self.labels = tuple(f"goal ({g[0]:g}, {g[1]:g})" for g in goals_arr)
        self.min_angular_scale = float(self.sigma.min())
        self._n_wraps = np.array([wraps_needed(v) for v in self.sigma], dtype=np.int64)

    def __repr__(self):
        return f"GoalDirectedHuman(goals={self.goals.tolist()}, speed={self.speed:g}, sigma={self.sigma.tolist()})"

    def _means(self, pos: np.ndarray):
        """Direction to each goal (M, K) and a mask (M, K) of positions sitting on a goal."""
        dx = self.goals[None, :, 0] - pos[:, 0:1]
        dy = self.goals[None, :, 1] - pos[:, 1:2]
        at_goal = np.hypot(dx, dy) <= AT_GOAL_TOLERANCE
        return np.arctan2(dy, dx), at_goal

    def likelihood(self, headings, positions) -> np.ndarray:
        """P(u | x; λ) for every heading and position, 1/rad.

        Parameters, units and shapes as in `HumanModel.likelihood`.
        """
        h = as_headings(headings)
        pos = as_positions(positions)
        mu, at_goal = self._means(pos)
        dens = np.empty((len(pos), len(h), self.n_lambda))
        wrapped_normal_table(h, mu, self.sigma, self._n_wraps, dens)
        if at_goal.any():
            dens = np.where(at_goal[:, None, :], UNIFORM_DENSITY, dens)
        return dens

    def likelihood_at(self, headings, positions) -> np.ndarray:
        """P(u_n | x_n; λ) for paired headings and positions, 1/rad.

        Parameters, units and shapes as in `HumanModel.likelihood_at`.
        """
        h, pos = as_paired(headings, positions)
        mu, at_goal = self._means(pos)
        dens = np.empty((len(h), self.n_lambda))
        wrapped_normal_pairs(h, mu, self.sigma, self._n_wraps, dens)
        if at_goal.any():
            dens = np.where(at_goal, UNIFORM_DENSITY, dens)
        return dens

    def curvature_bounds(self):
        """Per λ, an upper bound of |d^2 P(u|x;λ) / du^2| over all u and x.

        Parameters, units and shapes as in `HumanModel.curvature_bounds`.
        """
        return np.array([wrapped_normal_curvature_bound(s) for s in self.sigma])

    def mean_headings(self, positions) -> np.ndarray:
        """The mode heading of each λ at each position.

        Parameters, units and shapes as in `HumanModel.mean_headings`.
        """
        mu, at_goal = self._means(as_positions(positions))
        return np.where(at_goal, np.nan, mu)

    def sample_headings(self, positions, lams, rng) -> np.ndarray:
        """One heading drawn from P(. | x_n; λ_n) for each path.

        Parameters, units and shapes as in `HumanModel.sample_headings`.
        """
        pos = as_positions(positions)
        lam = self._check_lambdas(lams, len(pos))
        mu, at_goal = self._means(pos)
        rows = np.arange(len(pos))
        u = mu[rows, lam] + self.sigma[lam] * rng.standard_normal(len(pos))
        arrived = at_goal[rows, lam]
        if arrived.any():
            u = np.where(arrived, rng.uniform(-math.pi, math.pi, len(pos)), u)
        return wrap_angle(u)
