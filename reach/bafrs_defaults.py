"""The narrow band of the BA-FRS predictors' default solver settings: its per-axis constants and
`default_band_settings`."""
from __future__ import annotations

# Narrow band of the predictors' default settings, per axis: half-width (cells) and what the stencils read beyond
# it. Along x and y 7 cells with extrapolated edges (V grows like a distance there), along each belief axis 10 cells
# with frozen edges, rebuilt when the front may have used up the band's slack (`Settings(band_rebuild="front")`).
# On the paper grid its sets are within 0.0041 cells of the full grid's (0.0035 on the default window; 1/100 of a
# cell is the requirement) with 37 % fewer cell updates than the uniform band of 10 cells with frozen edges
# (`UNIFORM_BAND`, the default before; 0.0024 cells) (docs/guide/solver.md; tests/test_narrowband.py).
DEFAULT_BAND_XY, DEFAULT_BAND_XY_EDGES = 7, "extrapolate"
DEFAULT_BAND_BELIEF, DEFAULT_BAND_BELIEF_EDGES = 10, "freeze"
UNIFORM_BAND, UNIFORM_BAND_EDGES = 10, "freeze"


def default_band_settings(n_belief_axes: int) -> dict:
    """The narrow-band fields of the BA-FRS predictors' default `Settings` for a grid (x, y, belief...).

    Parameters
    ----------
    n_belief_axes : int
        Belief axes of the grid (the model's number of hypotheses less one), >= 1.

    Returns
    -------
    dict
        `band` and `band_edges` (one entry per axis: x, y, then the belief axes), `band_rebuild` ("front") and
        `step_rate` ("band": the step and the front's speeds from the band's cells, the active box looked at only
        at rebuilds).
    """
    n = int(n_belief_axes)
    return {"band": (DEFAULT_BAND_XY,) * 2 + (DEFAULT_BAND_BELIEF,) * n,
            "band_edges": (DEFAULT_BAND_XY_EDGES,) * 2 + (DEFAULT_BAND_BELIEF_EDGES,) * n,
            "band_rebuild": "front", "step_rate": "band"}

