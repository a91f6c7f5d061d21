"""The interface of a stochastic heading policy of a walking person: P(u | x; λ), a density over headings in 1/rad.

A person is a planar point x = (h_x, h_y) in metres moving as x' = v (cos u, sin u). A model says how the
heading u is drawn at x for each hypothesis λ in {0, ..., K - 1}; the belief P(λ) (see `reach.beliefs`)
weighs the hypotheses. Every model's density is a density on the circle (it integrates to one over any interval
of length 2 pi). Angles are radians; headings are measured from +x, counter-clockwise. The models:
`reach.GoalDirectedHuman` (`reach.goal_directed_human`) and `reach.RationalIrrationalHuman`
(`reach.rational_irrational_human`).
"""
from __future__ import annotations

import numpy as np

from .errors import ModelError
from .model_inputs import as_headings, as_positions

#: Positions closer than this (metres) to a goal count as "at the goal" (heading to the goal undefined).
AT_GOAL_TOLERANCE = 1e-9


class HumanModel:
    """Base class of a heading policy with K hypotheses λ (the interface the predictors rely on).

    Subclasses implement `likelihood_at`, `likelihood`, `mean_headings` and `sample_headings`.

    Attributes
    ----------
    n_lambda : int
        K, the number of hypotheses.
    speed : float
        Walking speed, m/s (the top of the speed band when the model has one).
    min_speed : float
        The lowest walking speed, m/s, 0 <= min_speed <= speed; equal to `speed` (one speed) unless the model
        carries a speed band.
    labels : tuple of str
        One name per λ.
    min_angular_scale : float or None
        The narrowest feature of any heading density, rad, used to choose heading resolutions; None if unknown.
    """

    n_lambda: int
    speed: float
    labels: tuple = ()

    @property
    def min_speed(self) -> float:
        """The lowest walking speed (m/s): `speed` for a model of one speed."""
        return float(self.__dict__.get("_min_speed", self.speed))
    min_angular_scale: float | None = None

    def likelihood(self, headings, positions) -> np.ndarray:
        """P(u | x; λ) for every heading and position, 1/rad.

        Parameters
        ----------
        headings : array_like, shape (H,)
            Headings u, rad, measured from +x counter-clockwise.
        positions : array_like, shape (M, 2) or (2,)
            Positions x, m.

        Returns
        -------
        numpy.ndarray, shape (M, H, K)
            The density of each heading at each position under each hypothesis λ, 1/rad.

        Raises
        ------
        ModelError
            When the headings or positions are not finite numbers of those shapes.
        """
        h = as_headings(headings)
        pos = as_positions(positions)
        out = np.empty((len(pos), len(h), self.n_lambda))
        for m in range(len(pos)):
            out[m] = self.likelihood_at(h, np.broadcast_to(pos[m], (len(h), 2)))
        return out

    def likelihood_at(self, headings, positions) -> np.ndarray:
        """P(u_n | x_n; λ) for paired headings and positions, 1/rad.

        Parameters
        ----------
        headings : array_like, shape (N,)
            Headings u_n, rad.
        positions : array_like, shape (N, 2)
            Positions x_n, m, one per heading.

        Returns
        -------
        numpy.ndarray, shape (N, K)
            The density of heading n at position n under each hypothesis λ, 1/rad.

        Raises
        ------
        ModelError
            When the inputs are not finite or their lengths differ.
        """
        raise NotImplementedError

    def mean_headings(self, positions) -> np.ndarray:
        """The mode heading of each λ at each position.

        Parameters
        ----------
        positions : array_like, shape (M, 2) or (2,)
            Positions, m.

        Returns
        -------
        numpy.ndarray, shape (M, K)
            Mode headings, rad, in [-π, π); nan where there is none (a uniform density).
        """
        raise NotImplementedError

    def sample_headings(self, positions, lams, rng) -> np.ndarray:
        """One heading drawn from P(. | x_n; λ_n) for each path.

        Parameters
        ----------
        positions : array_like, shape (N, 2)
            Positions, m.
        lams : array_like of int, shape (N,) or scalar
            Hypothesis index of each path, in [0, K).
        rng : numpy.random.Generator
            Random number generator.

        Returns
        -------
        numpy.ndarray, shape (N,)
            Headings, rad, in [-π, π).

        Raises
        ------
        ModelError
            When a λ is not an integer in [0, K) or the positions are malformed.
        """
        raise NotImplementedError

    def sample_heading(self, position, lam, rng) -> float:
        """One heading drawn from P(. | position; λ = lam).

        Parameters
        ----------
        position : array_like, shape (2,)
            Position, m.
        lam : int
            Hypothesis index in [0, K).
        rng : numpy.random.Generator
            Random number generator.

        Returns
        -------
        float
            A heading, rad, in [-π, π).

        Raises
        ------
        ModelError
            When `lam` is not an integer in [0, K).
        """
        lam = self._check_lambda(lam)
        return float(self.sample_headings(as_positions(position), np.array([lam]), rng)[0])

    def curvature_bounds(self):
        """Per λ, an upper bound of |d^2 P(u|x;λ) / du^2| over all u and x.

        `reach.controls` uses it to find every allowed arc narrower than its heading samples.

        Returns
        -------
        numpy.ndarray, shape (K,), or None
            The bounds, 1/rad^3; None if unknown.
        """
        return

    def mixture_density(self, headings, positions, belief) -> np.ndarray:
        """The belief mixture sum_λ P(λ) P(u | x; λ), 1/rad.

        Parameters
        ----------
        headings : array_like, shape (H,)
            Headings, rad.
        positions : array_like, shape (M, 2) or (2,)
            Positions, m.
        belief : array_like, shape (K,) or (M, K)
            One belief for all positions, or one per position.

        Returns
        -------
        numpy.ndarray, shape (M, H)
            The mixture density of each heading at each position, 1/rad.
        """
        lik = self.likelihood(headings, positions)
        b = np.asarray(belief, dtype=float)
        if b.ndim == 1:
            return lik @ b
        return np.einsum("mhk,mk->mh", lik, b)

    def _check_lambda(self, lam) -> int:
        if isinstance(lam, (bool, np.bool_)) or not isinstance(lam, (int, np.integer)):
            raise ModelError(f"λ must be an integer index in [0, {self.n_lambda}), got {lam!r}")
        if not 0 <= int(lam) < self.n_lambda:
            raise ModelError(f"λ = {lam} is out of range [0, {self.n_lambda})")
        return int(lam)

    def _check_lambdas(self, lams, n: int) -> np.ndarray:
        lam = np.asarray(lams)
        if lam.ndim == 0:
            lam = np.full(n, int(lam))
        if lam.shape != (n,) or not np.issubdtype(lam.dtype, np.integer):
            raise ModelError(f"lams must be {n} integers, got {lams!r}")
        if np.any((lam < 0) | (lam >= self.n_lambda)):
            raise ModelError(f"λ values {np.unique(lam)} out of range [0, {self.n_lambda})")
        return lam.astype(np.int64)
