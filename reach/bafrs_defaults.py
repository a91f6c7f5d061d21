"""The defaults of the BA-FRS predictors' belief grid and solver: the belief cells and belief allowance per number
of hypotheses (`default_belief_cells`, `default_belief_estimate`) and the narrow band (`default_band_settings`)."""
from __future__ import annotations

import math

# The belief grid of the automatic window. With two hypotheses (one belief axis) 61 points and the "least"
# allowance (the smaller of the worst-model bound and the estimate from a solve at half the belief resolution):
# on the tightness case of docs/guide/bafrs_numerics.md ("How tight the result is") 1.23 times the converged area
# instead of 1.35 with 41 points and the bound, for about 2.5 times the CPU time. With three or more hypotheses
# the belief grid has belief_cells^(K-1) points per (x, y) cell: 41 points and the bound, as before.
DEFAULT_BELIEF_CELLS_ONE_AXIS, DEFAULT_BELIEF_ESTIMATE_ONE_AXIS = 61, "least"
DEFAULT_BELIEF_CELLS, DEFAULT_BELIEF_ESTIMATE = 41, "bound"

# Narrow band of the predictors' default settings, per axis: half-width (cells) and what the stencils read beyond
# it. Along x and y 7 cells with extrapolated edges (V grows like a distance there), along each belief axis 10 cells
# with frozen edges on a belief axis of up to 41 points, in proportion to the belief cells beyond (15 cells at 61
# points: the belief slab's front is as wide in probability, so it spans more cells), rebuilt when the front may
# have used up the band's slack (`Settings(band_rebuild="front")`).
# On the paper grid its sets are within 0.0041 cells of the full grid's (0.0035 on the default window of 41
# points; 0.0045 on 61 points, where 10 cells gave 0.017; 1/100 of a cell is the requirement) with 37 % fewer cell
# updates than the uniform band of 10 cells with frozen edges (`UNIFORM_BAND`, the default before; 0.0024 cells)
# (docs/guide/solver.md; tests/test_narrowband.py).
DEFAULT_BAND_XY, DEFAULT_BAND_XY_EDGES = 7, "extrapolate"
DEFAULT_BAND_BELIEF, DEFAULT_BAND_BELIEF_EDGES = 10, "freeze"
#: the belief cells up to which the belief band is `DEFAULT_BAND_BELIEF` cells wide
BAND_BELIEF_REFERENCE_CELLS = 41
UNIFORM_BAND, UNIFORM_BAND_EDGES = 10, "freeze"


def default_belief_cells(n_hypotheses: int) -> int:
    """The points per belief axis of the BA-FRS predictors' automatic window for a model of K hypotheses.

    Parameters
    ----------
    n_hypotheses : int
        K, the model's number of hypotheses.

    Returns
    -------
    int
        `DEFAULT_BELIEF_CELLS_ONE_AXIS` (61) for K = 2, `DEFAULT_BELIEF_CELLS` (41) otherwise.
    """
    return DEFAULT_BELIEF_CELLS_ONE_AXIS if int(n_hypotheses) == 2 else DEFAULT_BELIEF_CELLS


def default_belief_estimate(n_hypotheses: int) -> str:
    """The default belief allowance (`reach.BAFRSPredictor(belief_estimate=...)`) for a model of K hypotheses.

    Parameters
    ----------
    n_hypotheses : int
        K, the model's number of hypotheses.

    Returns
    -------
    str
        "least" for K = 2, "bound" otherwise.
    """
    return DEFAULT_BELIEF_ESTIMATE_ONE_AXIS if int(n_hypotheses) == 2 else DEFAULT_BELIEF_ESTIMATE


def band_belief_cells(belief_cells: int) -> int:
    """The default narrow band's half-width (cells) along a belief axis of `belief_cells` points.

    Parameters
    ----------
    belief_cells : int
        Points of the belief axis.

    Returns
    -------
    int
        `DEFAULT_BAND_BELIEF` (10) up to `BAND_BELIEF_REFERENCE_CELLS` (41) points, beyond that in proportion to the
        belief cells (rounded up: 15 at 61 points).
    """
    scaled = DEFAULT_BAND_BELIEF * (int(belief_cells) - 1) / (BAND_BELIEF_REFERENCE_CELLS - 1)
    return max(DEFAULT_BAND_BELIEF, math.ceil(scaled - 1e-9))


def default_band_settings(n_belief_axes: int, belief_cells: int = BAND_BELIEF_REFERENCE_CELLS) -> dict:
    """The narrow-band fields of the BA-FRS predictors' default `Settings` for a grid (x, y, belief...).

    Parameters
    ----------
    n_belief_axes : int
        Belief axes of the grid (the model's number of hypotheses less one), >= 1.
    belief_cells : int, optional
        Points per belief axis (the most of any axis); default 41. The belief band is `band_belief_cells` of it.

    Returns
    -------
    dict
        `band` and `band_edges` (one entry per axis: x, y, then the belief axes), `band_rebuild` ("front") and
        `step_rate` ("band": the step and the front's speeds from the band's cells, the active box looked at only
        at rebuilds).
    """
    n = int(n_belief_axes)
    return {"band": (DEFAULT_BAND_XY,) * 2 + (band_belief_cells(belief_cells),) * n,
            "band_edges": (DEFAULT_BAND_XY_EDGES,) * 2 + (DEFAULT_BAND_BELIEF_EDGES,) * n,
            "band_rebuild": "front", "step_rate": "band"}
