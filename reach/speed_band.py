"""A person's speed band relative to the speed observed: [v_lo, v_hi] = [a v_obs, b v_obs + c].

A fixed model speed (a high quantile of all walking speeds) runs ahead of slow walkers and behind fast ones. The
band follows the person: v_obs is the mean speed over the last `window` seconds of observations, and the band's
coefficients are quantiles fitted on training tracks (`fit_relative_speed_band`): `a` the `low_quantile` of the
ratio (future mean speed) / v_obs, and (b, c) the `high_quantile` linear quantile regression of the future mean
speed on v_obs. The future mean speed at look-ahead t is |y(t0 + t) - y(t0)| / t (the straight-line speed, which
is what decides whether the person is inside a set at t). A person seen only once has no observed speed: the band
is then [0, `fallback`] (the fitted single speed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ReachError

#: Default seconds of observations behind the observed speed.
DEFAULT_WINDOW = 0.8


class SpeedBandError(ReachError):
    """A speed band with coefficients out of range, or too few samples to fit one."""


def observed_speed(times, positions, window: float = DEFAULT_WINDOW) -> float | None:
    """The mean speed (m/s) over the last `window` s of observations: |p_last - p_first| / (t_last - t_first),
    p_first the earliest observation at most `window` s (and at least one observation) before the last one.

    Parameters
    ----------
    times : array_like, shape (N,)
        Observation times, s, increasing.
    positions : array_like, shape (N, 2)
        Observed positions, m.
    window : float, optional
        Seconds of observations used, > 0 (default 0.8).

    Returns
    -------
    float or None
        The speed, m/s; None with fewer than two observations.
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    if len(t) < 2:
        return None
    first = min(int(np.searchsorted(t, t[-1] - window - 1e-9)), len(t) - 2)
    return float(np.hypot(*(p[-1] - p[first])) / (t[-1] - t[first]))


@dataclass(frozen=True)
class RelativeSpeedBand:
    """The speed band [low_ratio v_obs, high_ratio v_obs + high_offset] (m/s) of a person observed at v_obs.

    Parameters
    ----------
    low_ratio : float
        a >= 0: the lowest speed as a share of the observed speed.
    high_ratio : float
        b >= 0: the top speed's slope in the observed speed.
    high_offset : float
        c >= 0, m/s: the top speed of a person observed standing.
    window : float, optional
        Seconds of observations behind the observed speed (default 0.8).
    fallback : float, optional
        The top speed (m/s) of a person without an observed speed (seen once); default 1.5.
    min_top : float, optional
        The least top speed, m/s (default 0.1).

    Raises
    ------
    SpeedBandError
        When a coefficient is negative or not finite, or the window, fallback or min_top is not positive.
    """

    low_ratio: float
    high_ratio: float
    high_offset: float
    window: float = DEFAULT_WINDOW
    fallback: float = 1.5
    min_top: float = 0.1

    def __post_init__(self):
        for name in ("low_ratio", "high_ratio", "high_offset"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
                raise SpeedBandError(f"speed band {name} must be a finite number >= 0, got {v!r}")
        for name in ("window", "fallback", "min_top"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise SpeedBandError(f"speed band {name} must be a positive number, got {v!r}")

    def band(self, v_obs: float | None) -> tuple:
        """(v_lo, v_hi), m/s, of a person observed at `v_obs` m/s (None: not yet observed moving or standing).

        Parameters
        ----------
        v_obs : float or None
            The observed speed, m/s, >= 0, or None.

        Returns
        -------
        tuple of float
            0 <= v_lo <= v_hi, v_hi >= min_top; (0, fallback) for None.
        """
        if v_obs is None:
            return 0.0, float(max(self.fallback, self.min_top))
        v = max(float(v_obs), 0.0)
        hi = max(self.high_ratio * v + self.high_offset, self.min_top)
        return float(min(self.low_ratio * v, hi)), float(hi)

    def to_list(self) -> list:
        """[low_ratio, high_ratio, high_offset, window, fallback, min_top] (the calibration file's form)."""
        return [self.low_ratio, self.high_ratio, self.high_offset, self.window, self.fallback, self.min_top]

    @classmethod
    def from_list(cls, values) -> RelativeSpeedBand:
        """The band of `to_list` values (six numbers)."""
        v = list(values)
        if len(v) != 6:
            raise SpeedBandError(f"a speed band is six numbers (low_ratio, high_ratio, high_offset, window, "
                                 f"fallback, min_top), got {values!r}")
        return cls(*(float(x) for x in v))


def band_samples(samples, step: float, window: float = DEFAULT_WINDOW) -> tuple:
    """(v_obs (n,), future mean speeds (n,)) over every sample and look-ahead k step, k >= 1, of `samples`
    (`reach.conformal.Sample`): the observed speed of the sample, and |y_k - y_0| / (k step)."""
    vo, vf = [], []
    for s in samples:
        v = observed_speed(s.obs_times, s.obs_positions, window)
        if v is None:
            continue
        d = np.hypot(*(s.truth[1:] - s.truth[0]).T) / (step * np.arange(1, len(s.truth)))
        vo.extend([v] * len(d))
        vf.extend(d.tolist())
    return np.asarray(vo, dtype=float), np.asarray(vf, dtype=float)


def quantile_line(x, y, tau: float) -> tuple:
    """The linear quantile regression y ~ b x + c at quantile `tau` with b, c >= 0 (minimum pinball loss,
    a linear program): returns (b, c)."""
    from scipy.optimize import linprog
    n = len(x)
    # variables: b, c, u (n, y above the line), w (n, below); b x + c + u - w = y
    cost = np.concatenate([[0.0, 0.0], np.full(n, tau), np.full(n, 1.0 - tau)])
    from scipy.sparse import csr_matrix, hstack, identity
    a_eq = hstack([csr_matrix(np.column_stack([x, np.ones(n)])), identity(n), -identity(n)], format="csr")
    res = linprog(cost, A_eq=a_eq, b_eq=y, bounds=[(0, None)] * (2 + 2 * n), method="highs")
    if res.status != 0:
        raise SpeedBandError(f"the quantile regression of the future speed failed: {res.message}")
    return float(res.x[0]), float(res.x[1])


def fit_relative_speed_band(samples, step: float, low_quantile: float = 0.05, high_quantile: float = 0.95,
                            window: float = DEFAULT_WINDOW, fallback: float = 1.5,
                            max_points: int = 4000, seed: int = 0) -> RelativeSpeedBand:
    """Fit the band's coefficients on training samples (see the module docstring).

    Parameters
    ----------
    samples : list of reach.conformal.Sample
        Training samples (observations and true future positions every `step` s).
    step : float
        Seconds between look-aheads.
    low_quantile, high_quantile : float, optional
        Quantiles in (0, 1) of the lowest and top speed (defaults 0.05 and 0.95).
    window : float, optional
        Seconds of observations behind the observed speed (default 0.8).
    fallback : float, optional
        The top speed of a person without an observed speed, m/s (default 1.5).
    max_points : int, optional
        At most this many (sample, look-ahead) pairs enter the regression, drawn at random (default 4000).
    seed : int, optional
        Seed of that draw.

    Returns
    -------
    RelativeSpeedBand
        low_ratio = the low quantile of v_future / v_obs over observed speeds >= 0.2 m/s (people walking), and
        the high quantile line b v_obs + c of v_future.

    Raises
    ------
    SpeedBandError
        For quantiles outside (0, 1) or fewer than 20 pairs.
    """
    if not (0 < low_quantile < 1 and 0 < high_quantile < 1):
        raise SpeedBandError(f"band quantiles must lie in (0, 1), got {low_quantile!r} and {high_quantile!r}")
    vo, vf = band_samples(samples, step, window)
    if len(vo) < 20:
        raise SpeedBandError(f"{len(vo)} (sample, look-ahead) pairs are too few to fit a speed band (need 20)")
    walking = vo >= 0.2
    low = float(np.quantile(vf[walking] / vo[walking], low_quantile)) if walking.sum() >= 20 else 0.0
    if len(vo) > max_points:
        idx = np.random.default_rng(seed).choice(len(vo), size=max_points, replace=False)
        vo, vf = vo[idx], vf[idx]
    b, c = quantile_line(vo, vf, high_quantile)
    return RelativeSpeedBand(max(low, 0.0), b, c, float(window), float(fallback))
