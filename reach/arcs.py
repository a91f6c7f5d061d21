"""`ArcSet`: unions of arcs of the circle (allowed headings), one union per cell.

An arc is a pair (start, end) of radians with start in [-pi, pi) and start < end <= start + 2 pi, running
counter-clockwise from start to end (so end may exceed pi for an arc through pi); the whole circle is
(-pi, pi). `reach.controls` computes these sets exactly from a model and a belief.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .angles import TWO_PI, wrap_angle


@dataclass(frozen=True)
class ArcSet:
    """Unions of arcs for M cells.

    Each arc runs counter-clockwise from start (in [-pi, pi)) to end (start < end <= start + 2 pi); the arcs of
    a cell are disjoint and sorted by start; a full circle is the single arc (-pi, pi).

    Parameters
    ----------
    starts : numpy.ndarray, shape (M, A)
        Arc starts, rad; nan in unused slots.
    ends : numpy.ndarray, shape (M, A)
        Arc ends, rad; nan in unused slots.
    """

    starts: np.ndarray
    ends: np.ndarray

    @property
    def n_cells(self) -> int:
        """Number of cells M."""
        return self.starts.shape[0]

    @property
    def counts(self) -> np.ndarray:
        """Number of arcs per cell, int array of shape (M,)."""
        return np.sum(np.isfinite(self.starts), axis=1)

    @property
    def lengths(self) -> np.ndarray:
        """Arc lengths, shape (M, A), rad; 0 in unused slots."""
        return np.nan_to_num(self.ends - self.starts, nan=0.0)

    @property
    def measure(self) -> np.ndarray:
        """Total allowed angle per cell, shape (M,), rad in [0, 2 pi]."""
        return self.lengths.sum(axis=1)

    def subset(self, rows) -> "ArcSet":
        """The arcs of some cells.

        Parameters
        ----------
        rows : array_like of int or bool
            An index array or a mask of shape (M,).

        Returns
        -------
        ArcSet
            The selected rows.
        """
        return ArcSet(self.starts[rows], self.ends[rows])

    def to_lists(self) -> list:
        """The arcs as plain lists.

        Returns
        -------
        list of list of tuple of float
            One list of (start, end) tuples (rad) per cell.
        """
        return [[(float(s), float(e)) for s, e in zip(rs, re) if np.isfinite(s)] for rs, re in zip(self.starts, self.ends)]

    def contains(self, headings, tol: float = 0.0) -> np.ndarray:
        """Whether headings lie in the set.

        Parameters
        ----------
        headings : array_like, shape (N,) or (M, N)
            Headings, rad: shared by all cells, or one row per cell.
        tol : float
            Tolerance, rad: each arc is widened by `tol` at both ends.

        Returns
        -------
        numpy.ndarray of bool, shape (M, N)
            True where heading n lies in the arcs of cell m.
        """
        u = np.asarray(headings, dtype=float)
        if u.ndim == 1:
            u = np.broadcast_to(u, (self.n_cells, len(u)))
        offset = np.mod(u[:, :, None] - self.starts[:, None, :] + tol, TWO_PI)  # (M, N, A)
        with np.errstate(invalid="ignore"):
            inside = offset <= (self.ends - self.starts)[:, None, :] + 2 * tol
        return np.any(inside, axis=2)

    def sample_uniform(self, rng, margin: float = 0.0) -> np.ndarray:
        """One heading per cell drawn uniformly on the set shrunk by `margin` at each arc end.

        Arcs no wider than 2 margin contribute their midpoint with weight zero unless every arc is that narrow,
        in which case the widest arc's midpoint is returned.

        Parameters
        ----------
        rng : numpy.random.Generator
            Random number generator.
        margin : float
            Shrinkage at each arc end, rad.

        Returns
        -------
        numpy.ndarray, shape (M,)
            Headings, rad, in [-pi, pi); nan for a cell without arcs.
        """
        length = self.lengths
        full = length >= TWO_PI - 1e-12
        shrunk = np.where(full, length, np.maximum(length - 2 * margin, 0.0))
        total = shrunk.sum(axis=1)
        out = np.full(self.n_cells, np.nan)
        has = total > 0
        if has.any():
            draw = rng.uniform(0.0, 1.0, self.n_cells) * total
            cum = np.cumsum(shrunk, axis=1)
            k = np.minimum(np.sum(cum <= draw[:, None], axis=1), shrunk.shape[1] - 1)
            rows = np.arange(self.n_cells)
            before = cum[rows, k] - shrunk[rows, k]
            u = self.starts[rows, k] + np.where(full[rows, k], 0.0, margin) + (draw - before)
            out[has] = u[has]
        narrow = ~has & (self.counts > 0)
        if narrow.any():
            k = np.argmax(length[narrow], axis=1)
            r = np.nonzero(narrow)[0]
            out[narrow] = 0.5 * (self.starts[r, k] + self.ends[r, k])
        return wrap_angle(out)

    def edges(self, margin: float = 0.0):
        """Arc ends moved `margin` inward.

        Parameters
        ----------
        margin : float
            Inward move, rad.

        Returns
        -------
        lower : numpy.ndarray, shape (M, A)
            Moved starts, rad.
        upper : numpy.ndarray, shape (M, A)
            Moved ends, rad. An arc narrower than 2 margin gives its midpoint twice; a full circle and unused
            slots give nan.
        """
        length = self.lengths
        full = length >= TWO_PI - 1e-12
        m = np.minimum(margin, 0.5 * length)
        lower = np.where(full, np.nan, self.starts + m)
        upper = np.where(full, np.nan, self.ends - m)
        return lower, upper

    def project(self, headings, margin: float = 0.0) -> np.ndarray:
        """The heading nearest to each given heading in the set shrunk by `margin`.

        Parameters
        ----------
        headings : array_like, shape (M,)
            One heading per cell, rad.
        margin : float
            Shrinkage at each arc end, rad.

        Returns
        -------
        numpy.ndarray, shape (M,)
            Headings, rad, in [-pi, pi): a heading already inside the shrunk set unchanged, otherwise the nearest
            shrunk arc end; nan where the set is empty.
        """
        u = wrap_angle(headings)
        lower, upper = self.edges(margin)
        length = self.lengths
        full = np.any(length >= TWO_PI - 1e-12, axis=1)
        with np.errstate(invalid="ignore"):
            inner_len = upper - lower
            off = np.mod(u[:, None] - lower, TWO_PI)
            inside = np.any(off <= inner_len, axis=1)
            d_low = np.abs(wrap_angle(u[:, None] - lower))
            d_up = np.abs(wrap_angle(u[:, None] - upper))
        d_low = np.where(np.isfinite(lower), d_low, np.inf)
        d_up = np.where(np.isfinite(upper), d_up, np.inf)
        cand = np.concatenate([lower, upper], axis=1)
        dist = np.concatenate([d_low, d_up], axis=1)
        k = np.argmin(dist, axis=1)
        nearest = cand[np.arange(len(u)), k]
        out = np.where(inside | full, u, nearest)
        out = np.where(self.counts > 0, out, np.nan)
        return wrap_angle(out)


def _normalise_arcs(arcs) -> list:
    """Union of (start, end) arcs on the circle as disjoint arcs in the canonical form, sorted by start."""
    items = []
    for s, e in arcs:
        length = float(e) - float(s)
        if not length > 0:
            continue
        if length >= TWO_PI - 1e-15:
            return [(-math.pi, math.pi)]
        s0 = float(wrap_angle(s))
        items.append((s0, s0 + length))
    if not items:
        return []
    items.sort()
    merged = []  # sweep the arcs and their copies one turn later, so overlaps through pi merge too
    for s, e in items + [(s + TWO_PI, e + TWO_PI) for s, e in items]:
        if merged and s <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], e)
        else:
            merged.append([s, e])
    base = [m for m in merged if m[0] < math.pi]
    last_start, last_end = base[-1]
    if last_end - last_start >= TWO_PI - 1e-15:
        return [(-math.pi, math.pi)]
    # only the last arc can pass pi; it already absorbed the copies of the first arcs it overlaps
    kept = [(s, e) for s, e in base[:-1] if s + TWO_PI > last_end]
    return kept + [(last_start, last_end)]
