"""The argument checks of the predictors' `predict` and constructor: prediction times, a measured position and
non-negative numbers, each as a clean array or float, or a `reach.ModelError` naming the offending value."""
from __future__ import annotations

import math

import numpy as np

from .errors import ModelError


def _check_times(times):
    """Prediction times (s) as a float64 (T,) array: one flat sequence of at least two finite, strictly
    increasing numbers (the first is the time of the measurement); ModelError naming the value otherwise."""
    try:
        t = np.asarray(times, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"prediction times must be a sequence of numbers (seconds), got {times!r}") from None
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ModelError(f"prediction times must be one flat sequence of at least two finite, strictly increasing "
                         f"numbers (seconds), got {times!r}")
    return t


def _check_position(position):
    """A position as a float64 (2,) array of finite metres; ModelError naming the value otherwise."""
    try:
        x = np.asarray(position, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"position must be two finite coordinates (metres), got {position!r}") from None
    if x.shape != (2,) or not np.all(np.isfinite(x)):
        raise ModelError(f"position must be two finite coordinates (metres), got {position!r}")
    return x



def _non_negative(name: str, value, unit: str) -> float:
    """`value` as a finite float >= 0; ModelError naming `name` and the value otherwise."""
    if isinstance(value, bool) or np.ndim(value) != 0:
        raise ModelError(f"{name} must be a non-negative number ({unit}), got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a non-negative number ({unit}), got {value!r}") from None
    if not (math.isfinite(v) and v >= 0):
        raise ModelError(f"{name} must be a non-negative number ({unit}), got {value!r}")
    return v

