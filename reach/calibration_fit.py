"""Fitting the person model of a calibration: speed quantile, and the heading mixture by maximum likelihood.

The model is the rational / irrational person around the last observed heading (`reach.RationalIrrationalHuman`
with an observed nominal heading): its speed a quantile of the step speeds (`step_speeds`), its heading spread
sigma and its prior P(rational) the maximum-likelihood (EM) fit of the mixture w WN(0, sigma^2) + (1 - w) / (2 pi)
(`fit_heading_mixture`) over the deviations of the future displacement headings from the last observed one
(`heading_deviations`).
"""
from __future__ import annotations

import math

import numpy as np

from .conformal import CalibrationError, as_tracks
from .angles import wrap_angle
from .wrapped_normal import wrapped_normal_pdf
from .online import observed_heading


def step_speeds(tracks) -> np.ndarray:
    """Speeds (m/s) of every displacement between consecutive samples of the tracks."""
    v = [np.hypot(*np.diff(p, axis=0).T) / np.diff(t) for t, p in as_tracks(tracks) if len(t) > 1]
    return np.concatenate(v) if v else np.zeros(0)


def heading_deviations(samples, min_step: float = 0.01) -> np.ndarray:
    """Deviations (rad, in [-pi, pi)) of the headings of the future displacements (between look-aheads) from the
    last observed heading, over all samples with an observed heading."""
    out = []
    for s in samples:
        seen = [observed_heading(a, b, min_step) for a, b in zip(s.obs_positions[:-1], s.obs_positions[1:])]
        seen = [h for h in seen if h is not None]
        h0 = seen[-1] if seen else None
        if h0 is None:
            continue
        for a, b in zip(s.truth[:-1], s.truth[1:]):
            h = observed_heading(a, b, min_step)
            if h is not None:
                out.append(h - h0)
    return wrap_angle(np.asarray(out, dtype=float))


def fit_heading_mixture(deviations, sigma0: float = 0.3, w0: float = 0.8, iterations: int = 200):
    """Maximum-likelihood (EM) fit of w WN(0, sigma^2) + (1 - w) / (2 pi) to heading deviations (rad).

    Returns (sigma, w): the spread (rad, clipped to [0.02, 1.5]) and the weight of the rational component."""
    d = np.asarray(deviations, dtype=float)
    if len(d) < 10:
        raise CalibrationError(f"{len(d)} heading deviations are too few to fit the heading model (need 10)")
    sigma, w = float(sigma0), float(w0)
    for _ in range(iterations):
        a = w * wrapped_normal_pdf(d, sigma)
        r = a / (a + (1 - w) / (2 * math.pi))
        w_new = float(np.clip(r.mean(), 1e-3, 1 - 1e-3))
        sigma_new = float(np.clip(math.sqrt(np.sum(r * d * d) / max(np.sum(r), 1e-12)), 0.02, 1.5))
        done = abs(w_new - w) < 1e-7 and abs(sigma_new - sigma) < 1e-7
        sigma, w = sigma_new, w_new
        if done:
            break
    return sigma, w

