"""The heading density of many cells, less the threshold δ: g(u) = sum_λ P(λ) P(u | x; λ) - δ.

`_CellDensities` evaluates g for M cells (a position and a belief each) on shared headings, at per-cell headings,
and carries the model's curvature bound and mode headings, which the arc search of `reach.controls` uses to find
arcs narrower than a heading sample. The checks of δ and of a sample count live here too: every caller of the
arc search (`reach.controls`, `reach.heading_mask`, `reach.montecarlo`) validates with them.
"""
from __future__ import annotations

import numpy as np

from .belief_checks import validate_belief
from .errors import ModelError
from .human_model import HumanModel
from .model_inputs import as_positions

_CHUNK = 4096  # cells per chunk when sampling densities (bounds memory to chunk x samples x K)


def _check_delta(delta) -> float:
    if not (np.ndim(delta) == 0 and np.isfinite(delta) and delta >= 0):
        raise ModelError(f"δ must be a finite, non-negative density threshold (1/rad), got {delta!r}")
    return float(delta)


def _check_samples(n: int, name: str = "n_samples") -> int:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 8:
        raise ModelError(f"{name} must be an integer >= 8, got {n!r}")
    return int(n)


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
