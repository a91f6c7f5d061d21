"""Stochastic heading policies of a walking person: P(u | x; λ), a density over headings u in 1/rad.

A person is a planar point x = (h_x, h_y) in metres moving as x' = v (cos u, sin u). A model says how the
heading u is drawn at x for each hypothesis λ in {0, ..., K - 1}; the belief P(λ) (see `reach.beliefs`)
weighs the hypotheses. Every density here is wrapped on the circle (it integrates to one over any interval
of length 2 pi). Angles are radians; headings are measured from +x, counter-clockwise.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .errors import ModelError

TWO_PI = 2.0 * math.pi
UNIFORM_DENSITY = 1.0 / TWO_PI
# Positions closer than this (metres) to a goal count as "at the goal" (heading to the goal undefined).
AT_GOAL_TOLERANCE = 1e-9


def wrap_angle(angle):
    """Angle(s) wrapped to [-pi, pi).

    Parameters
    ----------
    angle : float or array_like
        Angles, rad.

    Returns
    -------
    numpy.ndarray
        The angles wrapped to [-pi, pi), rad, of the input's shape (a 0-d array for a scalar).
    """
    return np.mod(np.asarray(angle, dtype=float) + math.pi, TWO_PI) - math.pi


def wraps_needed(sigma: float) -> int:
    """Number W of 2 pi shifts on each side so sum_{k=-W..W} N(d + 2 pi k; 0, sigma^2) is exact to ~1e-17.

    The first omitted term is at least exp(-((2W + 1) pi)^2 / (2 sigma^2)), which we keep below e^-40.
    """
    sigma = float(sigma)
    return max(0, int(math.ceil((math.sqrt(80.0) * sigma / math.pi - 1.0) / 2.0)))


@njit(cache=True)
def _wrap_scalar(x):
    """x wrapped to [-pi, pi) (a few subtractions for the usual small offsets, modulo otherwise)."""
    two_pi = 2.0 * math.pi
    if x >= math.pi or x < -math.pi:
        if abs(x) < 8.0 * math.pi:
            while x >= math.pi:
                x -= two_pi
            while x < -math.pi:
                x += two_pi
        else:
            x = (x + math.pi) % two_pi - math.pi
    return x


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
def _wn_table(headings, mu, sigma, n_wraps, out):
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
                d = _wrap_scalar(headings[h] - c)
                out[m, h, k] = _wn_value(d, inv[k], norm[k], q, k, n_wraps[k])


@njit(cache=True)
def _wn_pairs(headings, mu, sigma, n_wraps, out):
    """out[n, k] = WN(headings[n] - mu[n, k]; sigma[k]) (1/rad)."""
    n_n, n_k = mu.shape
    inv = 0.5 / (sigma * sigma)
    norm = 1.0 / (math.sqrt(2.0 * math.pi) * sigma)
    q = _shift_factors(inv, n_wraps)
    for n in range(n_n):
        for k in range(n_k):
            d = _wrap_scalar(headings[n] - mu[n, k])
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
    n = np.arange(1, int(math.ceil(12.0 / sigma)) + 10, dtype=float)
    return float(np.sum(n * n * np.exp(-0.5 * (n * sigma) ** 2)) / math.pi) * (1.0 + 1e-9)


def _check_positive(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ModelError(f"{name} must be finite and positive, got {value!r}")
    return arr


def as_positions(positions, name: str = "positions") -> np.ndarray:
    """Positions as a float64 array of shape (M, 2) (a single (2,) point becomes (1, 2)); NaN -> ModelError."""
    try:
        pos = np.asarray(positions, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers of shape (M, 2) or (2,), got {positions!r}") from None
    if pos.ndim == 1:
        pos = pos.reshape(1, -1)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ModelError(f"{name} must have shape (M, 2) or (2,), got shape {np.shape(positions)}")
    if not np.all(np.isfinite(pos)):
        raise ModelError(f"{name} must be finite, got {positions!r}")
    return pos


def as_headings(headings, name: str = "headings") -> np.ndarray:
    """Headings as a float64 1-D array (radians); NaN -> ModelError."""
    try:
        h = np.asarray(headings, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers (radians), got {headings!r}") from None
    if not np.all(np.isfinite(h)):
        raise ModelError(f"{name} must be finite, got {headings!r}")
    return h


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
        return None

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
        self.speed = float(_check_positive("speed", speed))
        sig = _check_positive("sigma", sigma)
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
        _wn_table(h, mu, self.sigma, self._n_wraps, dens)
        if at_goal.any():
            dens = np.where(at_goal[:, None, :], UNIFORM_DENSITY, dens)
        return dens

    def likelihood_at(self, headings, positions) -> np.ndarray:
        """P(u_n | x_n; λ) for paired headings and positions, 1/rad.

        Parameters, units and shapes as in `HumanModel.likelihood_at`.
        """
        h = as_headings(headings)
        pos = as_positions(positions)
        if len(pos) != len(h):
            raise ModelError(f"likelihood_at needs as many positions as headings, got {len(pos)} and {len(h)}")
        mu, at_goal = self._means(pos)
        dens = np.empty((len(h), self.n_lambda))
        _wn_pairs(h, mu, self.sigma, self._n_wraps, dens)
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
        self.sigma = float(_check_positive("sigma", sigma))
        self.speed = float(_check_positive("speed", speed))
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
        _wn_table(h, mu.reshape(-1, 1), np.array([self.sigma]), self._n_wraps, rational)
        out[..., 0] = np.where(undefined[:, None], UNIFORM_DENSITY, rational[..., 0])
        out[..., 1] = UNIFORM_DENSITY
        return out

    def likelihood_at(self, headings, positions) -> np.ndarray:
        """P(u_n | x_n; λ) for paired headings and positions, 1/rad.

        Parameters, units and shapes as in `HumanModel.likelihood_at`.
        """
        h = as_headings(headings)
        pos = as_positions(positions)
        if len(pos) != len(h):
            raise ModelError(f"likelihood_at needs as many positions as headings, got {len(pos)} and {len(h)}")
        mu, undefined = self._nominal(pos)
        out = np.empty((len(h), 2))
        rational = np.empty((len(h), 1))
        _wn_pairs(h, mu.reshape(-1, 1), np.array([self.sigma]), self._n_wraps, rational)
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
