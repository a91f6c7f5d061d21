"""The xy-resolution margin of a BA-FRS prediction: how far every (x, y) set is grown outward for the xy grid.

The raw zero level set of a solve lags the converged set: on the xy grid (about first order in the xy cell) and on
the belief grid (`reach.belief_resolution`). Two ways to cover the xy part (`XY_MARGINS`,
`reach.BAFRSPredictor(xy_margin=...)`):

- ``"cell"``: one xy cell in set mode, half a cell in tube mode (`reach.default_margin`), then the belief allowance
  on top: the buffer at each time is cell + allowance.
- ``"shared"``: the buffer at each time is the larger of that cell margin and `XY_SHARED_CELLS` cells (0.3 in set
  mode; in tube mode the half-cell margin itself) + the belief allowance. Where the belief allowance is small (early times, a belief that does not move, an allowance of 0) it
  is the one-cell margin; where it is large, the allowance's excess over the belief lag covers most of the xy lag.
  benchmarks/study_bafrs_xy_margin.py measures, for each configuration, the xy lag behind the sets solved on xy
  cells h / 2 and h / 4 (and, for two hypotheses, on h / 4 with a fine belief grid) plus that reference's own last
  refinement step, and the factor by which each buffer covers it. The shared margin covers it on the tightness
  case of `tests/test_tightness.py` (1.23 times the converged area there, against 1.35 with "cell") and on most
  configurations, but not on all (e.g. the two-goal model at δ 0.3, the observed-heading model at prior 0.9 on
  0.2 m cells), so "cell" is the default.
"""
from __future__ import annotations

import numpy as np

from .errors import ModelError
from .grid import Grid
from .solver import default_margin

#: The xy margins of `reach.BAFRSPredictor(xy_margin=...)`.
XY_MARGINS = ("cell", "shared")
#: The xy margin of ``xy_margin="shared"`` per solver mode, in xy cells, beneath the belief allowance (see the
#: module docstring). In tube mode it is the cell margin (half a cell): the measured tube-mode lag is not covered
#: by less, so there "shared" is "cell".
XY_SHARED_CELLS = {"set": 0.3, "tube": 0.5}

__all__ = ["XY_MARGINS", "XY_SHARED_CELLS", "belief_buffers", "check_xy_margin", "xy_margin"]


def check_xy_margin(kind) -> str:
    """The xy margin `kind` if it is one of `XY_MARGINS`.

    Parameters
    ----------
    kind : str
        The name of the xy margin.

    Returns
    -------
    str
        `kind`.

    Raises
    ------
    ModelError
        When `kind` is not one of `XY_MARGINS` (the message names it).
    """
    if not isinstance(kind, str) or kind not in XY_MARGINS:
        raise ModelError(f"xy_margin must be one of {', '.join(XY_MARGINS)}, got {kind!r}")
    return kind


def xy_margin(grid: Grid, mode: str = "set", kind: str = "cell") -> float:
    """The outward buffer (m) applied to every (x, y) set of a BA-FRS prediction before the belief allowance.

    Parameters
    ----------
    grid : Grid
        The prediction's grid; its first two axes are x and y (m).
    mode : {"set", "tube"}
        The solve's `Settings.mode`.
    kind : {"cell", "shared"}
        "cell": `reach.default_margin` (one cell in set mode, half a cell in tube mode); "shared":
        ``XY_SHARED_CELLS[mode]`` cells, never more than the "cell" margin.

    Returns
    -------
    float
        The margin, m (in units of the larger of the x and y spacings).

    Raises
    ------
    ModelError
        When `kind` is not one of `XY_MARGINS`.
    SettingsError
        When `mode` is neither "set" nor "tube".
    """
    cell_margin = default_margin(grid, (0, 1), mode)   # checks the mode
    if check_xy_margin(kind) == "cell":
        return cell_margin
    return min(XY_SHARED_CELLS[mode] * float(max(grid.spacing[0], grid.spacing[1])), cell_margin)


def belief_buffers(grid: Grid, mode: str, kind: str, allowance) -> np.ndarray:
    """The outward buffer (m) at each time on top of `xy_margin`: the belief allowance, with "shared" at least the
    rest of the cell margin.

    Parameters
    ----------
    grid : Grid
        The prediction's grid (x, y first, m).
    mode : {"set", "tube"}
        The solve's `Settings.mode`.
    kind : {"cell", "shared"}
        The xy margin.
    allowance : array_like, shape (T,)
        The belief allowance at each time, m (`reach.BAFRSPredictor.belief_margins`).

    Returns
    -------
    numpy.ndarray, shape (T,)
        "cell": `allowance`; "shared": max(allowance, cell margin - shared margin), so that the whole buffer
        xy_margin + this is max(cell margin, shared margin + allowance) at every time.

    Raises
    ------
    ModelError
        When `kind` is not one of `XY_MARGINS`.
    """
    allowance = np.asarray(allowance, dtype=float)
    if check_xy_margin(kind) == "cell":
        return allowance
    rest = default_margin(grid, (0, 1), mode) - xy_margin(grid, mode, kind)
    return np.maximum(allowance, rest)
