"""Where a level-set solution stops being a prediction: sets that reach the edge of their grid.

The level-set solution is not a prediction beyond the grid it was computed on, so a predicted set that comes
within `EDGE_CELLS` cells of the grid's boundary may be smaller than where the person can be. `edge_contact`
finds the times at which that happens, `window_pad` sizes automatic windows so that it does not, and
`apply_edge_policy` applies a predictor's `on_edge` choice ("raise" or "mark") to its occupancy.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .errors import OccupancyError, SettingsError, TruncatedPredictionError

if TYPE_CHECKING:
    from .occupancy import Occupancy

#: A predicted set counts as reaching the edge of its grid when a grid node at most this many cells from the
#: boundary of the (x, y) grid lies in the set (periodic axes have no edge).
EDGE_CELLS = 2


def edge_contact(grid, values, dims=(0, 1), level: float = 0.0, cells: int = EDGE_CELLS) -> np.ndarray:
    """Per time, whether {V <= level} reaches the edge of the grid over axes `dims`.

    A time counts when any node at most `cells` cells from a non-periodic end of one of the `dims` axes has
    V <= level (for any value of the other axes). Such a set may have been cut by the grid: the level-set solution
    is not a prediction beyond the grid, so the true set may extend past it.

    Parameters
    ----------
    grid : reach.Grid
        The grid `values` lives on.
    values : array_like of float, shape (T, *grid.shape) or (T, grid.shape[a], grid.shape[b])
        The value function V at each of T times, or, on a grid of more than two axes, its projection onto the two
        axes a < b of `dims` (the minimum over the others, `reach.Solution.projection`): a node of the projection
        is in the set exactly when one of the nodes it projects is, so both give the same answer.
    dims : tuple of int, optional
        The grid axes whose ends are edges (default (0, 1), position x and y).
    level : float, optional
        The level defining the set (default 0).
    cells : int, optional
        How many cells from a non-periodic end count as the edge (default `EDGE_CELLS` = 2).

    Returns
    -------
    numpy.ndarray of bool, shape (T,)
        True at the times at which the set reaches the edge.

    Raises
    ------
    OccupancyError
        When `values` has neither shape.
    """
    values = np.asarray(values)
    dims = tuple(int(d) for d in dims)
    pair = tuple(sorted(dims))
    # the projection onto the two axes `dims` (the minimum over the others): axis i of it is grid axis pair[i]
    projected = (grid.ndim > 2 and len(set(dims)) == 2 and values.ndim == 3 and all(0 <= d < grid.ndim for d in dims)
                 and values.shape[1:] == (grid.shape[pair[0]], grid.shape[pair[1]]))
    if not projected and (values.ndim != grid.ndim + 1 or values.shape[1:] != tuple(grid.shape)):
        raise OccupancyError(f"values of shape {values.shape} do not match a grid of shape {grid.shape} (nor are "
                             f"they its projection onto axes {dims})")
    cells = int(cells)
    hit = np.zeros(values.shape[0], dtype=bool)
    for d in dims:
        if grid.periodic[d]:
            continue
        n = grid.shape[d]
        axis = pair.index(d) if projected else d
        # the two end slabs as views (no copy of the values); the same nodes as before when they overlap
        for part in (slice(0, min(cells + 1, n)), slice(max(n - cells - 1, 0), n)):
            sub = values[(slice(None),) * (axis + 1) + (part,)]
            hit |= (sub <= level).reshape(values.shape[0], -1).any(axis=1)
    return hit


def window_pad(pad: float, cell: float, spread_cells: float = 0.0) -> float:
    """The pad (m) an automatic window adds around the farthest reachable point.

    Parameters
    ----------
    pad : float
        The pad asked for (m).
    cell : float
        The window's cell size (m).
    spread_cells : float, optional
        How many cells beyond the farthest reachable point the set may reach (default 0).

    Returns
    -------
    float
        `pad`, but at least EDGE_CELLS + 1/2 + `spread_cells` cells of size `cell` (m), so that a set reaching no
        farther than `spread_cells` cells beyond that point never comes within EDGE_CELLS cells of the window's
        edge.
    """
    return max(float(pad), (EDGE_CELLS + 0.5 + float(spread_cells)) * float(cell))


#: What a predictor may do when its set reaches the edge of its grid (see `apply_edge_policy`).
ON_EDGE_CHOICES = ("raise", "mark")


def check_on_edge(on_edge) -> str:
    """`on_edge` checked against `ON_EDGE_CHOICES`.

    Parameters
    ----------
    on_edge : str
        A predictor's choice for a set reaching the edge of its grid.

    Returns
    -------
    str
        `on_edge`, which is "raise" or "mark".

    Raises
    ------
    SettingsError
        When `on_edge` is anything else.
    """
    if on_edge not in ON_EDGE_CHOICES:
        raise SettingsError(f"on_edge must be one of {ON_EDGE_CHOICES}, got {on_edge!r}")
    return on_edge


def apply_edge_policy(occupancy: Occupancy, edge_time: float | None, grid, on_edge: str,
                      who: str) -> Occupancy:
    """Apply a predictor's `on_edge` choice to its `occupancy`, whose set first reached the grid's edge at
    `edge_time`.

    Parameters
    ----------
    occupancy : reach.Occupancy
        The prediction.
    edge_time : float or None
        The first time (s) at which its set reached the edge of `grid`; None: never.
    grid : reach.Grid
        The grid it was computed on (axes 0 and 1 are x and y, m).
    on_edge : str
        "raise" or "mark" (see `check_on_edge`).
    who : str
        The predictor's name, for the error message.

    Returns
    -------
    reach.Occupancy
        `occupancy` itself when `edge_time` is None; for "mark", the occupancy with `truncated_from` = the earlier
        of `edge_time` and its own `truncated_from`.

    Raises
    ------
    TruncatedPredictionError
        For "raise" and an `edge_time`: naming the time and the (x, y) bounds of `grid`.
    """
    if edge_time is None:
        return occupancy
    bounds = (grid.lo[0], grid.lo[1], grid.hi[0], grid.hi[1])
    if on_edge == "raise":
        raise TruncatedPredictionError(
            f"{who}: the predicted set reaches the edge of its grid x in [{bounds[0]:g}, {bounds[2]:g}] m, "
            f"y in [{bounds[1]:g}, {bounds[3]:g}] m at t = {edge_time:g} s (within {EDGE_CELLS} cells of it), so "
            f"the person may be outside it from then on; use a larger grid (or the automatic window, grid=None), "
            f"or pass on_edge='mark' to get the occupancy marked truncated_from = {edge_time:g} s",
            edge_time, bounds)
    cut = edge_time if occupancy.truncated_from is None else min(edge_time, occupancy.truncated_from)
    return occupancy.__class__(occupancy.times, occupancy.sets, cut)
