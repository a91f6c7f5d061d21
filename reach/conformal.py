"""Split conformal prediction for predicted sets, per look-ahead, and the samples it is computed on.

A *sample* is one moment of a recorded track: the positions observed over the last `history` seconds up to a time
t0, and the true positions at the look-aheads t0 + k step, k = 0..K (linear between the track's samples).
The nonconformity score of a sample at look-ahead k is how far the predicted set S_k must grow to contain the
true position y_k: s_k = max(0, dist(y_k, S_k)) (0 inside, inf for an empty set).

With n calibration scores at look-ahead k, q_k is their ceil((n + 1)(1 - alpha))-th smallest value (inf when
that rank exceeds n: too few samples for the requested coverage). For a new sample exchangeable with the
calibration samples, P(y_k in S_k grown by q_k) >= 1 - alpha (Vovk et al. 2005; Lei et al. 2018), at every
look-ahead separately. Samples are split between fitting and calibration by track, never with points of one
track on both sides; several samples of one track are dependent, so the guarantee is exact with one sample per
track (`per_track=1`) and approximate otherwise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from .errors import ReachError


class CalibrationError(ReachError):
    """Tracks, a coverage level or a calibration file that cannot be used."""


@dataclass(frozen=True)
class Sample:
    """One prediction moment of a track: observed times (H,) s and positions (H, 2) m ending at t0 = times[-1],
    and the true positions (K + 1, 2) m at t0 + k step, k = 0..K; `track` is the index of its track."""

    track: int
    obs_times: np.ndarray
    obs_positions: np.ndarray
    truth: np.ndarray


def as_tracks(tracks) -> list:
    """Tracks as a list of (times (N,), positions (N, 2)) float arrays, checked (finite, times increasing).

    Each track is a pair (times, positions) or an object with `.times` and `.positions`."""
    out = []
    for i, tr in enumerate(tracks):
        if hasattr(tr, "times") and hasattr(tr, "positions"):
            t, p = tr.times, tr.positions
        else:
            try:
                t, p = tr
            except (TypeError, ValueError):
                raise CalibrationError(f"track {i}: expected (times, positions) or an object with .times and "
                                       f".positions, got {type(tr).__name__}") from None
        t = np.asarray(t, dtype=float).reshape(-1)
        p = np.asarray(p, dtype=float)
        if p.shape != (len(t), 2):
            raise CalibrationError(f"track {i}: {len(t)} times need positions of shape ({len(t)}, 2), got {p.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise CalibrationError(f"track {i}: times and positions must be finite")
        if np.any(np.diff(t) <= 0):
            raise CalibrationError(f"track {i}: times must increase strictly")
        out.append((t, p))
    return out


def make_samples(tracks, history: float, horizon: float, step: float, stride: float | None = None) -> list:
    """The samples of every track: t0 at the track's own sample times with `history` s of track before it
    (the observations are the track's samples in (t0 - history, t0]) and `horizon` s after it; successive t0
    of one track at least `stride` s apart (default: history + horizon, so windows do not overlap)."""
    tracks = as_tracks(tracks)
    for name, v in (("history", history), ("horizon", horizon), ("step", step)):
        if not (np.ndim(v) == 0 and np.isfinite(v) and v > 0):
            raise CalibrationError(f"{name} must be a positive number of seconds, got {v!r}")
    stride = history + horizon if stride is None else float(stride)
    n_k = int(round(horizon / step))
    look = step * np.arange(n_k + 1)
    out = []
    for i, (t, p) in enumerate(tracks):
        last = -math.inf
        for j in range(len(t)):
            t0 = t[j]
            if t0 - history < t[0] - 1e-9 or t0 + look[-1] > t[-1] + 1e-9 or t0 - last < stride - 1e-9:
                continue
            obs = (t > t0 - history + 1e-9) & (t <= t0 + 1e-9)
            if obs.sum() < 2:
                continue
            tt = t0 + look
            truth = np.column_stack([np.interp(tt, t, p[:, 0]), np.interp(tt, t, p[:, 1])])
            out.append(Sample(i, t[obs].copy(), p[obs].copy(), truth))
            last = t0
    return out


def split_tracks(n_tracks: int, fraction: float, seed: int = 0):
    """A random split of track indices: (first part with round(fraction n) tracks, the rest), both sorted."""
    if not 0 < fraction < 1:
        raise CalibrationError(f"the fit fraction must lie in (0, 1), got {fraction!r}")
    perm = np.random.default_rng(seed).permutation(n_tracks)
    k = int(round(fraction * n_tracks))
    return np.sort(perm[:k]), np.sort(perm[k:])


def subsample(samples: list, max_samples: int | None, seed: int = 0, per_track: int | None = None) -> list:
    """At most `per_track` samples of each track and `max_samples` in all, drawn at random (order kept)."""
    rng = np.random.default_rng(seed)
    idx = np.arange(len(samples))
    if per_track is not None:
        by_track = {}
        for k in rng.permutation(len(samples)):
            by_track.setdefault(samples[k].track, []).append(k)
        idx = np.sort(np.concatenate([v[:per_track] for v in by_track.values()] or [np.zeros(0, int)]))
    if max_samples is not None and len(idx) > max_samples:
        idx = np.sort(rng.choice(idx, size=max_samples, replace=False))
    return [samples[int(k)] for k in idx]


def set_scores(occ, truth, signed: bool = False) -> np.ndarray:
    """s_k = distance (m) from truth[k] to the set at occ.times[k] (0 inside, inf if the set is empty): (K + 1,).

    With `signed`, a point inside scores minus its distance to the set's boundary (how far the set could shrink
    and still hold it)."""
    truth = np.asarray(truth, dtype=float)
    out = np.empty(len(truth))
    for k, (g, y) in enumerate(zip(occ.sets, truth)):
        if g.is_empty:
            out[k] = math.inf
            continue
        pt = shapely.Point(y[0], y[1])
        d = float(shapely.distance(g, pt))
        out[k] = -float(shapely.distance(g.boundary, pt)) if signed and d == 0.0 else d
    return out


def conformal_rank(n: int, alpha: float) -> int:
    """ceil((n + 1)(1 - alpha)): the rank (1-based) of the score that is the conformal quantile."""
    return int(math.ceil((n + 1) * (1.0 - alpha) - 1e-12))


def conformal_quantile(scores, alpha: float) -> np.ndarray:
    """Per look-ahead, the ceil((n + 1)(1 - alpha))-th smallest of n scores (inf where that rank exceeds n).

    Parameters
    ----------
    scores : array-like (n, K + 1) or (n,)
        Nonconformity scores (m) of n calibration samples.
    alpha : float
        Miscoverage level in (0, 1).

    Returns
    -------
    numpy.ndarray (K + 1,) or float
        The margins q_k (m).
    """
    if not (np.ndim(alpha) == 0 and 0 < alpha < 1):
        raise CalibrationError(f"alpha must lie in (0, 1), got {alpha!r}")
    s = np.asarray(scores, dtype=float)
    flat = s.ndim == 1
    s = s.reshape(len(s), 1) if flat else s.reshape(len(s), -1)
    n = len(s)
    r = conformal_rank(n, alpha)
    if n == 0 or r > n:
        q = np.full(s.shape[1], math.inf)
    else:
        q = np.sort(s, axis=0)[r - 1]
    return float(q[0]) if flat else q


def min_samples(alpha: float) -> int:
    """The fewest calibration samples with a finite conformal quantile: ceil(1 / alpha) - 1."""
    return int(math.ceil(1.0 / alpha - 1e-12)) - 1


def wilson_interval(successes, n, z: float = 1.959963984540054):
    """The Wilson score interval (lo, hi) of a binomial proportion (default 95 %); arrays broadcast."""
    k = np.asarray(successes, dtype=float)
    n = np.asarray(n, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        den = 1 + z * z / n
        c = (p + z * z / (2 * n)) / den
        h = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return np.where(n > 0, np.clip(c - h, 0.0, 1.0), 0.0), np.where(n > 0, np.clip(c + h, 0.0, 1.0), 1.0)


def score_samples(make_online, samples, progress: bool = False, signed: bool = False, per_speed: bool = False):
    """Scores and set areas of samples: each sample's observations go into a fresh `make_online()`
    (a `reach.OnlinePredictor`), whose prediction from t0 is scored against the truth; with `per_speed` every
    score is divided by the person's top speed (`online.speeds[1]`, m/s, of its speed band): seconds.

    Returns
    -------
    scores : numpy.ndarray (n, K + 1)
        Distances (m) from the true positions to the predicted sets (0 inside, or minus the distance to the
        boundary if `signed`).
    areas : numpy.ndarray (n, K + 1)
        Areas (m^2) of the predicted sets.
    """
    it = samples
    if progress:
        from tqdm.auto import tqdm
        it = tqdm(samples, desc="predict", unit="sample", leave=False)
    scores, areas = [], []
    for s in it:
        online = make_online()
        online.observe(s.obs_times, s.obs_positions)
        occ = online.predict()
        if len(occ.times) != len(s.truth):
            raise CalibrationError(f"the prediction has {len(occ.times)} times, the sample {len(s.truth)} "
                                   f"look-aheads (horizon and step must match)")
        sc = set_scores(occ, s.truth, signed)
        scores.append(sc / online.speeds[1] if per_speed else sc)
        areas.append(occ.areas())
    n_k = len(samples[0].truth) if samples else 0
    return np.array(scores).reshape(-1, n_k), np.array(areas).reshape(-1, n_k)
