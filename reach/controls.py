"""Allowed controls U(z) = {u : sum_λ P(λ) P(u | x; λ) >= δ}: the headings that are δ-likely at a state.

δ is a density threshold in 1/rad, so its meaning depends on the model's spread: the peak density of
N(0, sigma^2) is 1/(sqrt(2 pi) sigma) (0.508 at sigma = pi/4, 3.99 at sigma = 0.1), and the uniform density
is 1/(2 pi) = 0.159. δ = 0 allows every heading; a δ above the mixture's peak allows none.

U(z) is a union of arcs of the circle, computed here exactly (never merged into a hull, heading 0 not
special, arcs through ±pi kept whole). An arc is a pair (start, end) of radians with start in [-pi, pi) and
start < end <= start + 2 pi, the arc running counter-clockwise from start to end (so end may exceed pi for
an arc through pi); the whole circle is (-pi, pi). Arc ends are found by sampling the density and refining
each crossing of δ by root finding; arcs narrower than a sample are found from the model's curvature bound
(`HumanModel.curvature_bounds`). `allowed_mask` gives, on fixed heading samples, a mask that is never smaller
than the true set (`reach.heading_mask`). The arcs are `reach.arcs.ArcSet`.

The density of many cells is `reach.cell_densities`, the root finding and the search for narrow arcs
`reach.arc_search`; their names stay importable from here.
"""
from __future__ import annotations

import math

import numpy as np

from .angles import TWO_PI, wrap_angle
from .arc_search import (
    GOLDEN,
    _bisect,
    _brentq,
    _golden_max,
    _hidden_peaks,
    _peak_candidates,
    _root1,
)
from .arcs import ArcSet, _normalise_arcs
from .cell_densities import _CHUNK, _CellDensities, _check_delta, _check_samples
from .errors import ModelError
from .human_model import HumanModel
from .model_inputs import as_positions

# The names moved to `reach.cell_densities` and `reach.arc_search`, still importable from here (reach.heading_mask
# and reach.montecarlo import some of them from this module).
_MOVED = {"GOLDEN": GOLDEN, "_CHUNK": _CHUNK, "_CellDensities": _CellDensities, "_bisect": _bisect,
         "_brentq": _brentq, "_check_delta": _check_delta, "_check_samples": _check_samples,
         "_golden_max": _golden_max, "_hidden_peaks": _hidden_peaks, "_peak_candidates": _peak_candidates,
         "_root1": _root1}


def _find_arcs(dens: _CellDensities, n_samples: int, tol: float, refine_peaks: bool, use_brentq: bool) -> ArcSet:
    """Core: sample g on n headings, refine crossings and hidden peaks, assemble the arcs of every cell."""
    m_cells = dens.n_cells
    h = TWO_PI / n_samples
    theta = -math.pi + h * np.arange(n_samples)
    g = dens.sample(theta)  # (M, H)
    ok = g >= 0
    nxt = np.roll(ok, -1, axis=1)
    cross_m, cross_j = np.nonzero(ok != nxt)  # a crossing in [theta_j, theta_j + h]
    is_start = ~ok[cross_m, cross_j]
    lo = theta[cross_j]
    hi = lo + h
    if use_brentq:
        brentq = _brentq()
        roots = np.empty(len(cross_m))
        for i, (m, a, b) in enumerate(zip(cross_m, lo, hi)):
            fa = float(dens.at(np.array([m]), np.array([a]))[0])
            fb = float(dens.at(np.array([m]), np.array([b]))[0])
            if fa == 0.0 or fb == 0.0 or np.sign(fa) == np.sign(fb):
                roots[i] = a if (fb < 0) else b  # the boundary sits on a sample; keep it outside-conservative
                continue
            roots[i] = brentq(lambda u, m=m: float(dens.at(np.array([m]), np.array([u]))[0]), a, b, xtol=tol * 1e-2,
                              rtol=4 * np.finfo(float).eps)
    else:
        roots = _bisect(dens, cross_m, lo, hi, lo_allowed=~is_start, tol=tol)

    # pair each start with the next end counter-clockwise, all cells at once (crossings alternate in type)
    counts = np.bincount(cross_m, minlength=m_cells)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    width = max(1, int(counts.max(initial=0)) // 2)
    starts = np.full((m_cells, width), np.nan)
    ends = np.full((m_cells, width), np.nan)
    if len(cross_m):
        rank = np.arange(len(cross_m)) - first[cross_m]
        shift = np.where(is_start[first[cross_m]], 0, 1)
        k = np.mod(rank - shift, counts[cross_m])
        arc, role = k // 2, k % 2
        starts[cross_m[role == 0], arc[role == 0]] = roots[role == 0]
        ends[cross_m[role == 1], arc[role == 1]] = roots[role == 1]
        s0 = wrap_angle(starts)
        ends = s0 + np.mod(ends - starts, TWO_PI)
        starts = s0
        order = np.argsort(starts, axis=1)  # nan last
        starts = np.take_along_axis(starts, order, axis=1)
        ends = np.take_along_axis(ends, order, axis=1)
    full = (counts == 0) & ok[:, 0]
    starts[full, 0], ends[full, 0] = -math.pi, math.pi
    arcs = ArcSet(starts, ends)

    if refine_peaks:
        cells, s_new, e_new = _hidden_peaks(dens, theta, g, tol, use_brentq)
        if len(cells):
            affected = np.unique(cells)
            merged = []
            for m in affected:
                own = [(a, b) for a, b in zip(arcs.starts[m], arcs.ends[m]) if np.isfinite(a)]
                merged.append(_normalise_arcs(own + list(zip(s_new[cells == m], e_new[cells == m]))))
            width = max([arcs.starts.shape[1]] + [len(x) for x in merged])
            starts = np.full((m_cells, width), np.nan)
            ends = np.full((m_cells, width), np.nan)
            starts[:, :arcs.starts.shape[1]] = arcs.starts
            ends[:, :arcs.ends.shape[1]] = arcs.ends
            for m, lst in zip(affected, merged):
                starts[m], ends[m] = np.nan, np.nan
                for j, (a, b) in enumerate(lst):
                    starts[m, j], ends[m, j] = a, b
            arcs = ArcSet(starts, ends)
    return arcs


# ---------------------------------------------------------------------------------------------------------------
# public functions
# ---------------------------------------------------------------------------------------------------------------

def default_samples(model: HumanModel, per_scale: float = 2.0, lowest: int = 72, highest: int = 720) -> int:
    """Heading samples for arc finding: `per_scale` per model.min_angular_scale (e.g. sigma), within [lowest, highest]."""
    scale = getattr(model, "min_angular_scale", None)
    if not scale or not np.isfinite(scale):
        return highest // 2
    return int(min(max(lowest, math.ceil(TWO_PI * per_scale / scale)), highest))


def allowed_arcs(density, delta: float, belief=None, position=None, *, n_samples: int = 720, tol: float = 1e-10,
                 refine_peaks: bool = True) -> list:
    """The arcs where a heading density is >= δ.

    The density is sampled on `n_samples` headings, each crossing of δ is refined with brentq to `tol`, and arcs
    narrower than a sample are searched around the model's modes (and, for a model, wherever its curvature
    bound allows one to hide).

    Parameters
    ----------
    density : callable or HumanModel
        A callable mapping headings (H,) in rad to densities (H,) in 1/rad, or a `HumanModel` (whose mixture
        sum_λ P(λ) P(u | x; λ) is used, with `belief` and `position`).
    delta : float
        Threshold δ >= 0, 1/rad.
    belief : array_like, shape (K,), optional
        The belief, needed with a model.
    position : array_like, shape (2,), optional
        The position, m, needed with a model.
    n_samples : int
        Headings sampled on the circle.
    tol : float
        Accuracy of each arc end, rad.
    refine_peaks : bool
        Search for arcs narrower than a sample.

    Returns
    -------
    list of tuple of float
        Disjoint (start, end) arcs, rad, sorted by start (convention: see `ArcSet`); [] when nothing is
        allowed, [(-pi, pi)] when everything is.

    Raises
    ------
    ModelError
        When `density` is neither a callable nor a model, a model comes without a belief and one position, or
        `delta` or `n_samples` is invalid.
    """
    delta = _check_delta(delta)
    n_samples = _check_samples(n_samples)
    if isinstance(density, HumanModel):
        if belief is None or position is None:
            raise ModelError("allowed_arcs with a model needs a belief and a position")
        pos = as_positions(position, "position")
        if len(pos) != 1:
            raise ModelError(f"allowed_arcs takes one position; use allowed_arcs_many for {len(pos)}")
        dens = _CellDensities.from_model(density, np.asarray(belief, dtype=float).reshape(1, -1), pos, delta)
    elif callable(density):
        dens = _CellDensities.from_callable(density, delta)
    else:
        raise ModelError(f"density must be a callable or a HumanModel, got {density!r}")
    return _find_arcs(dens, n_samples, tol, refine_peaks, use_brentq=True).to_lists()[0]


def allowed_arcs_many(model: HumanModel, beliefs, positions, delta: float, *, n_samples: int = 360,
                      tol: float = 1e-10, refine_peaks: bool = True) -> ArcSet:
    """The allowed arcs of M cells at once.

    Vectorised over cells: the mixture density is sampled on `n_samples` shared headings, crossings are refined
    by bisection to `tol` (the reported end is the one just outside the set), hidden narrow arcs are found from
    the model's curvature bound when `refine_peaks`.

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    beliefs : array_like, shape (K,) or (M, K)
        One belief for all cells, or one per cell.
    positions : array_like, shape (M, 2)
        Cell positions, m.
    delta : float
        Threshold δ >= 0, 1/rad.
    n_samples : int
        Shared headings sampled on the circle.
    tol : float
        Accuracy of each arc end, rad.
    refine_peaks : bool
        Search for arcs narrower than a sample.

    Returns
    -------
    ArcSet
        M rows: the arcs where the mixture density is >= δ.

    Raises
    ------
    ModelError
        When `delta`, `n_samples`, the beliefs or the positions are invalid.
    """
    delta = _check_delta(delta)
    n_samples = _check_samples(n_samples)
    dens = _CellDensities.from_model(model, beliefs, positions, delta)
    return _find_arcs(dens, n_samples, tol, refine_peaks, use_brentq=False)
