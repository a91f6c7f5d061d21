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
"""
from __future__ import annotations

import math

import numpy as np

from .belief_checks import validate_belief
from .errors import ModelError
from .arcs import ArcSet, _normalise_arcs
from .angles import TWO_PI, wrap_angle
from .human_model import HumanModel
from .model_inputs import as_positions

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
_CHUNK = 4096  # cells per chunk when sampling densities (bounds memory to chunk x samples x K)


def _check_delta(delta) -> float:
    if not (np.ndim(delta) == 0 and np.isfinite(delta) and delta >= 0):
        raise ModelError(f"δ must be a finite, non-negative density threshold (1/rad), got {delta!r}")
    return float(delta)


def _check_samples(n: int, name: str = "n_samples") -> int:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 8:
        raise ModelError(f"{name} must be an integer >= 8, got {n!r}")
    return int(n)


# ---------------------------------------------------------------------------------------------------------------
# the density of many cells
# ---------------------------------------------------------------------------------------------------------------

class _CellDensities:
    """g(u) = density(u) - δ for M cells: on shared headings, at per-cell headings, with curvature bounds."""

    def __init__(self, grid_fn, pair_fn, n_cells, delta, curvature=None, hints=None):
        self.grid_fn, self.pair_fn, self.n_cells, self.delta = grid_fn, pair_fn, n_cells, delta
        self.curvature = curvature  # (M,) bound of |g''| or None
        self.hints = hints  # (M, C) candidate peak headings (nan allowed) or None

    @classmethod
    def from_model(cls, model: HumanModel, beliefs, positions, delta):
        pos = as_positions(positions, "positions")
        b = validate_belief(beliefs, model.n_lambda)
        if b.ndim == 1:
            b = np.broadcast_to(b, (len(pos), model.n_lambda))
        if b.ndim != 2 or (len(pos) != len(b) and len(pos) != 1):
            raise ModelError(f"{len(pos)} positions do not pair with beliefs of shape {b.shape}")
        if len(pos) == 1 and len(b) > 1:
            pos = np.broadcast_to(pos, (len(b), 2))
        m = len(pos)
        # cells often share positions (a grid over (x, y) times belief values): tabulate each position once
        unique_pos, inverse = np.unique(pos, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        shared = len(unique_pos) < 0.5 * m

        def grid_fn(headings, rows=slice(None)):
            if not shared:
                return model.mixture_density(headings, pos[rows], b[rows])
            needed, local = np.unique(inverse[rows], return_inverse=True)
            lik = model.likelihood(headings, unique_pos[needed])  # (U, H, K)
            return np.einsum("mhk,mk->mh", lik[local.reshape(-1)], b[rows])

        def pair_fn(rows, headings):
            return np.einsum("nk,nk->n", model.likelihood_at(headings, pos[rows]), b[rows])

        bounds = model.curvature_bounds()
        curvature = None if bounds is None else b @ np.asarray(bounds, dtype=float)
        hints = model.mean_headings(pos)
        return cls(grid_fn, pair_fn, m, delta, curvature, hints)

    @classmethod
    def from_callable(cls, density, delta):
        def call(u):
            out = np.asarray(density(np.asarray(u, dtype=float)), dtype=float)
            if out.shape != np.shape(u):
                raise ModelError(f"the density function returned shape {out.shape} for headings of shape "
                                 f"{np.shape(u)}")
            return out

        return cls(lambda h, rows=slice(None): call(h)[None, :], lambda rows, h: call(h), 1, delta)

    def sample(self, headings) -> np.ndarray:
        """g on shared headings (H,) -> (M, H), in chunks of cells."""
        out = np.empty((self.n_cells, len(headings)))
        for a in range(0, self.n_cells, _CHUNK):
            rows = slice(a, min(a + _CHUNK, self.n_cells))
            out[rows] = self.grid_fn(headings, rows)
        return out - self.delta

    def at(self, rows, headings) -> np.ndarray:
        """g at per-item headings: rows (N,) cell indices, headings (N,) -> (N,)."""
        if len(rows) == 0:
            return np.empty(0)
        return self.pair_fn(rows, headings) - self.delta


def _golden_max(dens: _CellDensities, rows, lo, hi, iters: int = 40):
    """Vectorised golden-section search for the maximum of g on [lo, hi] per item; returns (argmax, max)."""
    a, b = lo.copy(), hi.copy()
    c = b - GOLDEN * (b - a)
    d = a + GOLDEN * (b - a)
    fc, fd = dens.at(rows, c), dens.at(rows, d)
    for _ in range(iters):
        left = fc >= fd  # the maximum lies in [a, d]
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        new_c = np.where(left, b - GOLDEN * (b - a), d)
        new_d = np.where(left, c, a + GOLDEN * (b - a))
        new_fc_needed = left
        x_new = np.where(new_fc_needed, new_c, new_d)
        f_new = dens.at(rows, x_new)
        fc, fd = np.where(left, f_new, fd), np.where(left, fc, f_new)
        c, d = new_c, new_d
    # the best point seen among the final bracket and its ends
    cand_x = np.stack([c, d, lo, hi], axis=1)
    cand_f = np.stack([fc, fd, dens.at(rows, lo), dens.at(rows, hi)], axis=1)
    k = np.argmax(cand_f, axis=1)
    idx = np.arange(len(rows))
    return cand_x[idx, k], cand_f[idx, k]


def _bisect(dens: _CellDensities, rows, lo, hi, lo_allowed, tol: float, max_iter: int = 100):
    """Vectorised bracketing root finder (Illinois regula falsi) for the boundary of {g >= 0} in [lo, hi].

    `lo_allowed` says which end is inside the set. The bracket always holds the boundary and shrinks below
    `tol` radians (a bisection step is forced whenever the false-position steps stall); returns the bracket
    end on the *outside* of the set, so arcs built from it are never too small.
    """
    a, b = np.array(lo, dtype=float), np.array(hi, dtype=float)
    if len(a) == 0:
        return a
    fa, fb = dens.at(rows, a), dens.at(rows, b)
    inside_a = np.asarray(lo_allowed, dtype=bool).copy()
    last = np.zeros(len(a), dtype=np.int8)  # which end moved last: -1 a, +1 b
    todo = np.nonzero(b - a > tol)[0]
    for it in range(max_iter):
        if len(todo) == 0:
            break
        aa, bb, ffa, ffb = a[todo], b[todo], fa[todo], fb[todo]
        denom = ffb - ffa
        with np.errstate(divide="ignore", invalid="ignore"):
            c = bb - ffb * (bb - aa) / denom
        width = bb - aa
        bad = ~np.isfinite(c) | (c <= aa) | (c >= bb)
        c = np.where(bad, 0.5 * (aa + bb), c)
        fc = dens.at(rows[todo], c)
        same_as_a = (fc >= 0) == inside_a[todo]
        # move the end on c's side; Illinois: halve the other end's value when the same end moves twice
        lt = last[todo]
        a[todo] = np.where(same_as_a, c, aa)
        fa[todo] = np.where(same_as_a, fc, np.where(lt == 1, 0.5 * ffa, ffa))
        b[todo] = np.where(same_as_a, bb, c)
        fb[todo] = np.where(same_as_a, np.where(lt == -1, 0.5 * ffb, ffb), fc)
        last[todo] = np.where(same_as_a, -1, 1)
        todo = todo[(b[todo] - a[todo]) > tol]
    return np.where(inside_a, b, a)


def _brentq():
    """scipy.optimize.brentq, imported on first use (scipy.optimize takes about 0.5 s to import)."""
    from scipy.optimize import brentq
    return brentq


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
            roots[i] = brentq(lambda u: float(dens.at(np.array([m]), np.array([u]))[0]), a, b, xtol=tol * 1e-2,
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


def _peak_candidates(dens: _CellDensities, theta, g, spacing_to_peak: float):
    """Samples (m, j) near which a maximum of g >= 0 may hide between samples, and the search half-width.

    With a curvature bound M2, a maximum p >= 0 lies within `spacing_to_peak` of a sample whose value is at least
    -M2 spacing^2 / 2: those samples (below zero) are the candidates. Without a bound: discrete local maxima below
    zero, and the samples nearest to the model's mode headings.
    """
    below = g < 0
    if dens.curvature is not None:
        drop = 0.5 * dens.curvature[:, None] * spacing_to_peak ** 2 * (1 + 1e-6) + 1e-14
        cm, cj = np.nonzero(below & (g >= -drop))
        return cm, cj
    left, right = np.roll(g, 1, axis=1), np.roll(g, -1, axis=1)
    local_max = below & (g > left) & (g >= right)
    cand = set(zip(*np.nonzero(local_max)))
    if dens.hints is not None:
        h = theta[1] - theta[0]
        hm, hk = np.nonzero(np.isfinite(dens.hints))
        j = np.mod(np.round((wrap_angle(dens.hints[hm, hk]) - theta[0]) / h).astype(int), len(theta))
        for m, jj in zip(hm, j):
            if below[m, jj]:
                cand.add((m, jj))
    if not cand:
        return np.empty(0, int), np.empty(0, int)
    arr = np.array(sorted(cand))
    return arr[:, 0], arr[:, 1]


def _hidden_peaks(dens: _CellDensities, theta, g, tol: float, use_brentq: bool):
    """Arcs around maxima >= 0 hiding between samples: arrays (cells, starts, ends) (possibly overlapping the
    sampled arcs, which the caller merges)."""
    h = theta[1] - theta[0]
    half_width = h / 2 if dens.curvature is not None else h
    cm, cj = _peak_candidates(dens, theta, g, h / 2)
    empty = (np.empty(0, int), np.empty(0), np.empty(0))
    if len(cm) == 0:
        return empty
    p, fp = _golden_max(dens, cm, theta[cj] - half_width, theta[cj] + half_width)
    found = fp >= 0
    if not found.any():
        return empty
    cm, p = cm[found], p[found]
    # the arc around p ends between p and the samples on either side of it; a side whose sample is inside
    # the set joins a sampled arc, and the arc is extended to that sample (the caller's union merges them)
    left = theta[0] + h * np.floor((p - theta[0]) / h)
    right = left + h
    left, right = np.minimum(left, p), np.maximum(right, p)
    left_in, right_in = dens.at(cm, left) >= 0, dens.at(cm, right) >= 0
    if use_brentq:
        s = np.array([_root1(dens, m, a, b, tol, True, False) for m, a, b in zip(cm, left, p)])
        e = np.array([_root1(dens, m, a, b, tol, True, True) for m, a, b in zip(cm, p, right)])
    else:
        s = _bisect(dens, cm, left, p, np.zeros(len(cm), bool), tol)
        e = _bisect(dens, cm, p, right, np.ones(len(cm), bool), tol)
    s = np.where(left_in, left, s)
    e = np.where(right_in, right, e)
    return cm, s, e


def _root1(dens, m, a, b, tol, use_brentq, lo_allowed):
    """One boundary of {g >= 0} in [a, b] for cell m (brentq if it brackets a sign change, else bisection)."""
    rows = np.array([m])
    if use_brentq:
        fa = float(dens.at(rows, np.array([a]))[0])
        fb = float(dens.at(rows, np.array([b]))[0])
        if np.sign(fa) != np.sign(fb) and fa != 0 and fb != 0:
            return _brentq()(lambda u: float(dens.at(rows, np.array([u]))[0]), a, b, xtol=tol * 1e-2,
                          rtol=4 * np.finfo(float).eps)
    return float(_bisect(dens, rows, np.array([a]), np.array([b]), np.array([lo_allowed]), tol)[0])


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
