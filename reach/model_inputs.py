"""Checked inputs of the people models: positions (M, 2) m, headings (H,) rad and positive parameters.

Each check returns float64 arrays or raises a `ModelError` naming the offending argument and value.
"""
from __future__ import annotations

import numpy as np

from .errors import ModelError


def check_positive(name: str, value) -> np.ndarray:
    """`value` as a float array, checked finite and positive (ModelError naming `name` otherwise)."""
    arr = np.asarray(value, dtype=float)
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ModelError(f"{name} must be finite and positive, got {value!r}")
    return arr


def as_positions(positions, name: str = "positions") -> np.ndarray:
    """Positions as a float64 array of shape (M, 2) (a single (2,) point becomes (1, 2)); NaN -> ModelError."""
    try:
        pos = np.asarray(positions, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers of shape (M, 2) or (2,), got {positions!r}") from None
    if pos.ndim == 1:
        pos = pos.reshape(1, -1)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ModelError(f"{name} must have shape (M, 2) or (2,), got shape {np.shape(positions)}")
    if not np.all(np.isfinite(pos)):
        raise ModelError(f"{name} must be finite, got {positions!r}")
    return pos


def as_headings(headings, name: str = "headings") -> np.ndarray:
    """Headings as a float64 1-D array (radians); NaN -> ModelError."""
    try:
        h = np.asarray(headings, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be numbers (radians), got {headings!r}") from None
    if not np.all(np.isfinite(h)):
        raise ModelError(f"{name} must be finite, got {headings!r}")
    return h


def as_paired(headings, positions) -> tuple:
    """Headings (N,) rad and positions (N, 2) m as `as_headings` and `as_positions` make them, paired one to one
    (`HumanModel.likelihood_at`); ModelError when their counts differ."""
    h = as_headings(headings)
    pos = as_positions(positions)
    if len(pos) != len(h):
        raise ModelError(f"likelihood_at needs as many positions as headings, got {len(pos)} and {len(h)}")
    return h, pos
