"""Calibration of a predictor from recorded tracks, with a coverage guarantee per look-ahead.

    cal = reach.calibrate(tracks, predictor="bafrs", alpha=0.05, horizon=3.2, step=0.4, history=3.2)
    cal.save("cal.toml"); cal = reach.Calibration.load("cal.toml"); online = cal.online()
    cal = reach.calibrate(tracks, "cv", groups=scene_of_each_track, coverage="every_group")

The training tracks are split by track into a fitting part and a calibration part (`fit_fraction`).
On the fitting part the person model is fitted (`reach.calibration_fit`: speed quantile, heading spread sigma and
prior P(rational) by maximum likelihood). On the calibration part each sample is predicted with that model
(`reach.OnlinePredictor`, clipped to the reach disk of the fitted speed) and the final margin per look-ahead is
chosen by split conformal prediction (`reach.conformal`): coverage >= 1 - alpha at every look-ahead on
exchangeable data. With coverage "every_group" the tracks carry group labels (recorded scenes) and the margin is
the largest of the groups' own conformal quantiles (`reach.group_conformal`): coverage >= 1 - alpha for a new
group exchangeable with any one of the calibration groups.
The same is done for every predictor kind (`reach.calibration_kinds`), so that they are compared at equal
coverage. The record of the result is `reach.Calibration` (`reach.calibration_record`).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .calibration_fit import fit_heading_mixture, heading_deviations, step_speeds
from .calibration_kinds import (
    NO_CLIP,
    PREDICTORS,
    RELATIVE_SPEED,
    check_kind,
    register_predictor,
)
from .calibration_record import Calibration
from .conformal import (
    CalibrationError,
    as_tracks,
    conformal_quantile,
    make_samples,
    score_samples,
    split_tracks,
    subsample,
)
from .group_conformal import (
    COVERAGES,
    check_group_options,
    group_labels,
    group_margins,
    stratified_split,
    subsample_groups,
)
from .speed_band import SpeedBandError, fit_relative_speed_band

# names of the module before it was split by idea, kept importable from here
_check_kind = check_kind
__all__ = [
    "NO_CLIP",
    "PREDICTORS",
    "RELATIVE_SPEED",
    "Calibration",
    "calibrate",
    "fit_heading_mixture",
    "heading_deviations",
    "register_predictor",
    "step_speeds",
]


def calibrate(tracks, predictor: str = "bafrs", alpha: float = 0.05, horizon: float = 3.2, step: float = 0.4,
              history: float = 3.2, *, fit_fraction: float = 0.5, max_samples: int | None = 200,
              per_track: int | None = None, stride: float | None = None, speed_quantile: float = 0.9,
              gamma: float = 1.0, r0: float = 0.3, clip: bool | None = None, shrink: bool = False,
              options: dict | None = None, seed: int = 0, data: str = "", progress: bool = False,
              coverage: str = "pooled", groups=None, min_group_samples: int | None = None,
              small_groups: str = "pool") -> Calibration:
    """Fit a person model on part of `tracks` and calibrate `predictor` on the rest (see the module docstring).

    Parameters
    ----------
    tracks : sequence
        (times (N,) s, positions (N, 2) m) pairs or objects with `.times` and `.positions`; at least two.
    predictor : str, optional
        "bafrs" (default), "bafrs:band" (speeds relative to the observed speed), "frs", "bayes", "cv" or a kind
        added with `register_predictor`.
    alpha : float, optional
        Miscoverage in (0, 1), default 0.05: the calibrated sets hold the true position with probability
        >= 1 - alpha per look-ahead.
    horizon : float, optional
        Seconds predicted ahead (default 3.2).
    step : float, optional
        Seconds between look-aheads (default 0.4).
    history : float, optional
        Seconds observed before each prediction (default 3.2).
    fit_fraction : float, optional
        Share of the tracks (by track) used to fit the model; the rest calibrates the margins (default 0.5).
    max_samples : int or None, optional
        At most this many calibration samples, chosen at random (default 200; None: all); with coverage
        "every_group" at most this many of each group.
    per_track : int or None, optional
        At most this many calibration samples per track (default None: no limit).
    stride : float or None, optional
        The least time (s) between two samples of one track (default history + horizon: no overlap).
    speed_quantile : float, optional
        The model speed is this quantile, in (0, 1], of the fitting tracks' step speeds (default 0.9; at least
        0.1 m/s).
    gamma : float, optional
        Belief observation rate (1/s), default 1.
    r0 : float, optional
        Initial disk radius (m), default 0.3.
    clip : bool or None, optional
        Whether to cut to the reach disk of the model speed (default None: yes but for "cv").
    shrink : bool, optional
        Signed scores (minus the distance to the boundary inside the set): a margin may then be negative and
        erode a set that is larger than 1 - alpha needs (for "frs": a smaller speed per look-ahead). The margin
        at look-ahead 0 is never negative. Default False.
    options : dict or None, optional
        The predictor's own options (default `PREDICTORS[kind][1]`).
    seed : int, optional
        Seed of the fit / calibration split and of the sample choice (default 0).
    data : str, optional
        A description of the tracks, stored in the calibration.
    progress : bool, optional
        Show a progress bar over the calibration samples (default False).
    coverage : {"pooled", "every_group"}, optional
        "pooled" (default): the margin is the conformal quantile of all calibration samples (coverage >= 1 - alpha
        for samples exchangeable with them). "every_group": the tracks are split into fitting and calibration
        tracks within every group, and the margin per look-ahead is the largest of the groups' own conformal
        quantiles (coverage >= 1 - alpha for a new group exchangeable with any one calibration group; see
        `reach.group_conformal`).
    groups : sequence of str or None, optional
        With "every_group": a group label per track (default None: each track's `.group`, else `.scene`).
        Ignored with "pooled".
    min_group_samples : int or None, optional
        With "every_group": the fewest calibration samples a group needs (default: the fewest with a finite
        quantile, ceil(1 / alpha) - 1; 19 at alpha = 0.05).
    small_groups : {"pool", "error"}, optional
        With "every_group": groups below `min_group_samples` are pooled into one group (default) or refused.

    Returns
    -------
    Calibration
        `ok` is False (and `online()` refuses) when the calibration samples are too few for 1 - alpha. With
        "every_group" it records the groups, their sample counts and their own quantiles (`group_margins`,
        `deciding_groups`).

    Raises
    ------
    CalibrationError
        For an unknown kind, alpha outside (0, 1), speed_quantile outside (0, 1], fewer than two tracks, fitting
        tracks without a displacement, options the predictor does not have, an unknown `coverage`, `groups` that
        are not one label per track, or (with "every_group") groups too small even when pooled.
    """
    check_kind(predictor)
    if coverage not in COVERAGES:
        raise CalibrationError(f"coverage must be one of {COVERAGES}, got {coverage!r}")
    if not (np.ndim(alpha) == 0 and 0 < alpha < 1):
        raise CalibrationError(f"alpha must lie in (0, 1), got {alpha!r}")
    if not 0 < speed_quantile <= 1:
        raise CalibrationError(f"speed_quantile must lie in (0, 1], got {speed_quantile!r}")
    raw_tracks = list(tracks)
    tracks = as_tracks(raw_tracks)
    if len(tracks) < 2:
        raise CalibrationError(f"calibration needs at least two tracks (one to fit, one to calibrate), "
                               f"got {len(tracks)}")
    labels = None
    if coverage == "every_group":
        check_group_options(alpha, min_group_samples, small_groups)
        labels = group_labels(raw_tracks, groups)
    if labels is None:
        fit_idx, cal_idx = split_tracks(len(tracks), fit_fraction, seed)
    else:   # every group on both sides
        fit_idx, cal_idx = stratified_split(labels, fit_fraction, seed)
    fit_tracks = [tracks[i] for i in fit_idx]
    speeds = step_speeds(fit_tracks)
    if len(speeds) == 0:
        raise CalibrationError("the fitting tracks have no displacement to fit a speed to")
    speed = max(0.1, float(np.quantile(speeds, speed_quantile)))
    fit_samples = make_samples(fit_tracks, history, horizon, step, stride)
    sigma, w = fit_heading_mixture(heading_deviations(fit_samples))
    unknown = set(options or {}) - set(PREDICTORS[predictor][1])
    if unknown:
        raise CalibrationError(f"options {sorted(unknown)} are not options of {predictor!r} "
                               f"({sorted(PREDICTORS[predictor][1])})")
    opts = {**PREDICTORS[predictor][1], **(options or {})}
    band = ()
    if predictor in RELATIVE_SPEED:
        q = opts.get("band_quantiles", (0.05, 0.95))
        try:
            band = tuple(fit_relative_speed_band(fit_samples, step, float(q[0]), float(q[1]),
                                                 window=float(opts.get("band_window", 0.8)),
                                                 fallback=speed).to_list())
        except (SpeedBandError, TypeError, IndexError, ValueError) as exc:
            raise CalibrationError(f"{predictor}: cannot fit the speed band (band_quantiles = {q!r}): {exc}") \
                from None
    base = Calibration(predictor=predictor, alpha=float(alpha), horizon=float(horizon), step=float(step),
                       history=float(history), speed=speed, sigma=sigma, prior=(w, 1.0 - w), gamma=float(gamma),
                       r0=float(r0), clip=(predictor not in NO_CLIP) if clip is None else bool(clip),
                       margins=(0.0,) * (round(horizon / step) + 1), n_calibration=0, shrink=bool(shrink),
                       options=opts, n_fit_tracks=len(fit_idx), n_calibration_tracks=len(cal_idx), data=str(data),
                       speed_band=band, coverage=coverage)
    cal_tracks = [tracks[i] for i in cal_idx]
    samples = make_samples(cal_tracks, history, horizon, step, stride)
    if labels is None:
        samples = subsample(samples, max_samples, seed, per_track)
    else:
        samples = subsample(samples, None, seed, per_track)
        keep = subsample_groups([labels[cal_idx[s.track]] for s in samples], max_samples, seed)
        samples = [samples[int(k)] for k in keep]
    if not samples:
        return replace(base, margins=(math.inf,) * len(base.margins))
    scores, _ = score_samples(lambda: base.online(calibrated=False), samples, progress, signed=shrink,
                              per_speed=base.speed_scaled)
    extra = {}
    if labels is None:
        margins = conformal_quantile(scores, alpha)
    else:
        gm = group_margins(scores, [labels[cal_idx[s.track]] for s in samples], alpha, min_group_samples,
                           small_groups)
        margins = gm.margins.copy()
        q = gm.quantiles.copy()
        q[:, 0] = np.maximum(q[:, 0], 0.0)
        extra = {"groups": gm.groups, "group_samples": gm.n, "group_margins": tuple(map(tuple, q))}
    margins[0] = max(margins[0], 0.0)
    return replace(base, margins=tuple(float(m) for m in margins), n_calibration=len(samples), **extra)
