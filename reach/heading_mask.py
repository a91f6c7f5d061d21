"""`allowed_mask`: the allowed headings on fixed heading samples, never smaller than the true set.

A sample u_j is allowed at a cell when the true allowed set {u : sum_λ P(λ) P(u | x; λ) >= δ} meets its
neighbourhood of half a sample spacing on either side (see `reach.controls` for the exact arcs).
"""
from __future__ import annotations

import math

import numpy as np

from .belief_checks import validate_belief
from .controls import _CHUNK, _CellDensities, _check_delta, _check_samples, _golden_max, _peak_candidates
from .errors import ModelError
from .angles import TWO_PI
from .human_model import HumanModel
from .model_inputs import as_positions


def sample_headings(n_headings: int, offset: float = -math.pi) -> np.ndarray:
    """n equally spaced headings offset + 2 pi k / n, k = 0..n-1 (radians)."""
    n_headings = _check_samples(n_headings, "n_headings")
    return offset + TWO_PI / n_headings * np.arange(n_headings)


def allowed_mask(model: HumanModel, beliefs, positions, delta: float, n_headings: int = 64,
                 offset: float = -math.pi) -> np.ndarray:
    """Which heading samples are allowed at each cell, the allowed set dilated by half a sample (never smaller).

    Heading sample u_j = offset + 2 pi j / H is allowed at cell m when the true allowed set of the cell
    {u : sum_λ P(λ) P(u | x; λ) >= δ} meets [u_j - pi/H, u_j + pi/H].

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses).
    beliefs : array_like, shape (K,) or (M, K)
        One belief for all cells, or one per cell.
    positions : array_like, shape (M, 2) or (2,)
        Cell positions, m (one position may be shared by all beliefs).
    delta : float
        Threshold δ >= 0, 1/rad.
    n_headings : int
        Number H of heading samples.
    offset : float
        The first heading sample, rad.

    Returns
    -------
    numpy.ndarray of bool, shape (M, H)
        True where sample j is allowed at cell m.

    Raises
    ------
    ModelError
        When the positions and beliefs do not pair up, or `delta`, `n_headings` or a belief is invalid.

    Notes
    -----
    Evaluated exactly without root finding: the density is sampled at the headings and at the midpoints
    between them (the ends of every neighbourhood); a maximum above δ hiding strictly between two of those
    points is found by a golden-section search wherever the model's curvature bound allows one (without a
    bound, around discrete local maxima and the model's modes).
    """
    delta = _check_delta(delta)
    n_headings = _check_samples(n_headings, "n_headings")
    pos = as_positions(positions, "positions")
    b = validate_belief(beliefs, model.n_lambda)
    n_cells = max(len(pos), 1 if b.ndim == 1 else len(b))
    if len(pos) not in (1, n_cells) or (b.ndim == 2 and len(b) not in (1, n_cells)) or b.ndim > 2:
        raise ModelError(f"{len(pos)} positions do not pair with beliefs of shape {b.shape}")
    pos = np.broadcast_to(pos, (n_cells, 2))
    b = np.broadcast_to(b if b.ndim == 2 else b[None], (n_cells, model.n_lambda))
    # process cells grouped by position, so each chunk tabulates few distinct positions
    order = np.lexsort((pos[:, 1], pos[:, 0]))
    mask = np.empty((n_cells, n_headings), dtype=bool)
    chunk = 4 * _CHUNK
    for a in range(0, n_cells, chunk):
        rows = order[a:a + chunk]
        dens = _CellDensities.from_model(model, b[rows], pos[rows], delta)
        mask[rows] = _mask_chunk(dens, n_headings, offset)
    return mask


def _mask_chunk(dens: _CellDensities, n_headings: int, offset: float) -> np.ndarray:
    """`allowed_mask` for the cells of one density object."""
    half = math.pi / n_headings
    fine = offset - half + half * np.arange(2 * n_headings)  # fine[2j + 1] = u_j, fine[2j] = u_j - half
    g = dens.sample(fine)  # (M, 2H)
    ok = g >= 0
    left_mid = ok[:, 0::2]
    centre = ok[:, 1::2]
    right_mid = np.roll(left_mid, -1, axis=1)
    mask = left_mid | centre | right_mid
    # maxima hiding strictly between fine points (spacing `half`): within half/2 of a fine point
    cm, cj = _peak_candidates(dens, fine, g, half / 2)
    if len(cm):
        width = half / 2 if dens.curvature is not None else half
        p, fp = _golden_max(dens, cm, fine[cj] - width, fine[cj] + width)
        hit = fp >= 0
        if hit.any():
            # sample j's closed neighbourhood is [u_j - half, u_j + half]; p may sit on a shared end
            pos_in = (p[hit] - (offset - half)) / (2 * half)
            j_lo = np.mod(np.floor(pos_in + 1e-12).astype(int), n_headings)
            j_hi = np.mod(np.ceil(pos_in - 1e-12).astype(int) - 1, n_headings)
            mask[cm[hit], j_lo] = True
            mask[cm[hit], j_hi] = True
    return mask
