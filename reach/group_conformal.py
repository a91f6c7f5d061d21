"""Conformal margins that hold in every group of the calibration data (worst-group split conformal).

Split conformal prediction (`reach.conformal`) guarantees coverage 1 - alpha for a new sample exchangeable with
the calibration samples. When the calibration data come in groups (recorded scenes, say) and the new sample
comes from a group not seen in calibration, that assumption fails: a margin calibrated on the pooled samples of
slow scenes is too small for a fast one.

The worst-group margin at look-ahead k is the largest of the groups' own conformal quantiles,

    q_k = max_g q_{g,k},   q_{g,k} = the ceil((n_g + 1)(1 - alpha))-th smallest of group g's n_g scores.

Each q_{g,k} alone gives P(y_k in S_k grown by q_{g,k}) >= 1 - alpha for a sample exchangeable with group g's
calibration samples; q_k >= q_{g,k} for every g, so the sets grown by q_k hold that coverage for a new sample
exchangeable with ANY ONE of the calibration groups (a Mondrian, group-conditional bound in its worst group).
It needs n_g >= ceil(1 / alpha) - 1 samples in every group (`reach.conformal.min_samples`); smaller groups
are pooled into one group or refused (`small_groups`).

    gm = group_margins(scores, labels, alpha=0.05)      # scores (n, K + 1), one label per sample
    gm.margins, gm.deciding                               # (K + 1,) margins, the group behind each
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .conformal import CalibrationError, conformal_quantile, min_samples

#: the values of `coverage` that `reach.calibrate` takes
COVERAGES = ("pooled", "every_group")
#: what `group_margins` does with groups of fewer than `min_group` samples
SMALL_GROUPS = ("pool", "error")


def group_labels(tracks, groups=None) -> list:
    """One group label (str) per track.

    Parameters
    ----------
    tracks : sequence
        The tracks, as given to `reach.calibrate`; a track may carry its label as `.group` or `.scene`.
    groups : sequence of str or None, optional
        A label per track (default None: each track's `.group`, else its `.scene`).

    Returns
    -------
    list of str
        The labels, in the order of `tracks`.

    Raises
    ------
    CalibrationError
        When `groups` has not one label per track, a label is empty, None or not a string or integer, or
        `groups` is None and a track has neither `.group` nor `.scene`.
    """
    tracks = list(tracks)
    if groups is None:
        out = []
        for i, tr in enumerate(tracks):
            label = getattr(tr, "group", None)
            label = getattr(tr, "scene", None) if label is None else label
            if label is None:
                raise CalibrationError(f"coverage='every_group' needs groups= (a label per track) or tracks with "
                                       f"a .group or .scene attribute; track {i} ({type(tr).__name__}) has "
                                       f"neither")
            out.append(label)
        groups = out
    elif isinstance(groups, (str, bytes)) or not hasattr(groups, "__len__"):
        raise CalibrationError(f"groups must be a sequence of labels, one per track, got {groups!r}")
    groups = list(groups)
    if len(groups) != len(tracks):
        raise CalibrationError(f"groups has {len(groups)} labels for {len(tracks)} tracks (one per track needed)")
    labels = []
    for i, g in enumerate(groups):
        if isinstance(g, (bool, np.bool_)) or not isinstance(g, (str, int, np.integer)) or str(g).strip() == "":
            raise CalibrationError(f"groups[{i}] = {g!r} is not a group label (a non-empty string or an integer)")
        labels.append(str(g))
    return labels


def stratified_split(labels, fraction: float, seed: int = 0):
    """A random split of item indices within every group: (the first part, round(fraction n_g) of each group's
    n_g items, but at least one item left on each side of a group with two or more; the rest), both sorted."""
    if not 0 < fraction < 1:
        raise CalibrationError(f"the fit fraction must lie in (0, 1), got {fraction!r}")
    rng = np.random.default_rng(seed)
    labels = np.asarray(labels, dtype=object)
    first, rest = [], []
    for g in dict.fromkeys(labels.tolist()):
        idx = np.flatnonzero(labels == g)
        perm = idx[rng.permutation(len(idx))]
        k = round(fraction * len(idx))
        if len(idx) >= 2:
            k = min(max(k, 1), len(idx) - 1)
        first.extend(perm[:k].tolist())
        rest.extend(perm[k:].tolist())
    return np.sort(np.asarray(first, dtype=int)), np.sort(np.asarray(rest, dtype=int))


def subsample_groups(sample_labels, max_per_group: int | None, seed: int = 0) -> np.ndarray:
    """Indices (sorted) of at most `max_per_group` items of every group, drawn at random (None: all)."""
    labels = np.asarray(sample_labels, dtype=object)
    if max_per_group is None:
        return np.arange(len(labels))
    rng = np.random.default_rng(seed)
    keep = []
    for g in dict.fromkeys(labels.tolist()):
        idx = np.flatnonzero(labels == g)
        if len(idx) > max_per_group:
            idx = rng.choice(idx, size=max_per_group, replace=False)
        keep.extend(int(i) for i in idx)
    return np.sort(np.asarray(keep, dtype=int))


@dataclass(frozen=True)
class GroupMargins:
    """The worst-group conformal margins and what is behind them.

    Parameters
    ----------
    groups : tuple of str
        The calibration groups (after pooling small ones: a pooled group is named by its members joined by "+").
    n : tuple of int
        Samples per group.
    quantiles : numpy.ndarray (G, K + 1)
        Each group's own conformal quantile per look-ahead (m, or s for speed-scaled scores).
    margins : numpy.ndarray (K + 1,)
        The largest of the groups' quantiles per look-ahead.
    """

    groups: tuple
    n: tuple
    quantiles: np.ndarray
    margins: np.ndarray

    @property
    def deciding(self) -> tuple:
        """The group whose quantile is the margin, per look-ahead (the first of ties)."""
        return tuple(self.groups[int(j)] for j in np.argmax(self.quantiles, axis=0))


def check_group_options(alpha: float, min_group: int | None = None, small_groups: str = "pool") -> int:
    """Check the options of `group_margins`; returns the fewest samples a group needs.

    Raises
    ------
    CalibrationError
        For alpha outside (0, 1), `small_groups` not one of `SMALL_GROUPS`, or `min_group` not an integer at
        least `reach.conformal.min_samples(alpha)`.
    """
    if not (np.ndim(alpha) == 0 and 0 < alpha < 1):
        raise CalibrationError(f"alpha must lie in (0, 1), got {alpha!r}")
    if small_groups not in SMALL_GROUPS:
        raise CalibrationError(f"small_groups must be one of {SMALL_GROUPS}, got {small_groups!r}")
    least = min_samples(alpha)
    if min_group is None:
        return least
    if isinstance(min_group, bool) or not isinstance(min_group, (int, np.integer)) or min_group < least:
        raise CalibrationError(f"min_group_samples = {min_group!r} must be an integer of at least {least}, the "
                               f"fewest samples with a finite conformal quantile at alpha = {alpha}")
    return int(min_group)


def group_margins(scores, labels, alpha: float, min_group: int | None = None,
                  small_groups: str = "pool") -> GroupMargins:
    """Per look-ahead, the largest over the groups of each group's split conformal quantile of its scores.

    Parameters
    ----------
    scores : array-like (n, K + 1)
        Nonconformity scores of n calibration samples.
    labels : sequence of str (n,)
        The group of each sample.
    alpha : float
        Miscoverage in (0, 1).
    min_group : int or None, optional
        The fewest samples a group needs (default and least: `reach.conformal.min_samples(alpha)`, the fewest
        with a finite quantile).
    small_groups : {"pool", "error"}, optional
        Groups with fewer than `min_group` samples are pooled into one group ("pool", default; it must then
        reach `min_group` itself) or refused ("error").

    Returns
    -------
    GroupMargins
        The groups, their sample counts and quantiles, and the margins.

    Raises
    ------
    CalibrationError
        For alpha outside (0, 1), not one label per score row, an unknown `small_groups`, a `min_group` below
        the least, or groups too small (naming them and their sample counts).
    """
    min_group = check_group_options(alpha, min_group, small_groups)
    s = np.asarray(scores, dtype=float)
    s = s.reshape(len(s), -1)
    labels = np.asarray([str(g) for g in labels], dtype=object)
    if len(labels) != len(s):
        raise CalibrationError(f"{len(labels)} group labels for {len(s)} scores (one per sample needed)")
    names = list(dict.fromkeys(labels.tolist()))
    counts = {g: int(np.sum(labels == g)) for g in names}
    small = [g for g in names if counts[g] < min_group]
    if small:
        detail = ", ".join(f"{g} ({counts[g]} samples)" for g in small)
        if small_groups == "error":
            raise CalibrationError(f"groups {detail} have fewer than the {min_group} samples that coverage "
                                   f"1 - {alpha} in every group needs")
        pooled = "+".join(small)
        n_pooled = sum(counts[g] for g in small)
        if n_pooled < min_group:
            raise CalibrationError(f"groups {detail} have fewer than the {min_group} samples that coverage "
                                   f"1 - {alpha} in every group needs, and pooled ({n_pooled} samples) still too "
                                   f"few; give them more tracks or merge their labels")
        labels = np.where(np.isin(labels, small), pooled, labels)
        names = [g for g in names if g not in small] + [pooled]
    if not names:
        raise CalibrationError("no calibration samples: every group is empty")
    quant = np.vstack([conformal_quantile(s[labels == g], alpha) for g in names])
    n = tuple(int(np.sum(labels == g)) for g in names)
    return GroupMargins(groups=tuple(names), n=n, quantiles=quant, margins=quant.max(axis=0))


def coverage_guarantee(alpha: float, n_group: int) -> float:
    """The coverage a group of n_group calibration samples guarantees in expectation for a sample exchangeable
    with them: ceil((n + 1)(1 - alpha)) / (n + 1) (>= 1 - alpha; nan when n is below the least)."""
    if n_group < min_samples(alpha):
        return math.nan
    return math.ceil((n_group + 1) * (1 - alpha) - 1e-12) / (n_group + 1)
