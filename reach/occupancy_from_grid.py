"""Occupancies from value functions on a grid: the sets {z : V(t, z) <= level} projected onto two grid axes
(`Occupancy.from_values`), and the first time such a set reaches the grid's edge (`Occupancy.first_edge_time`).

`OccupancyFromGrid` holds these two constructors; `reach.Occupancy` inherits them, so they are called as
`Occupancy.from_values(...)` and `Occupancy.first_edge_time(...)`.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .circumscribed import grown_simplified
from .contours import contour_set
from .errors import OccupancyError
from .grid_edges import EDGE_CELLS, edge_contact

if TYPE_CHECKING:
    from .occupancy import Occupancy


@njit(cache=True)
def _row_min(rows, out):
    """out[i] = min over j of rows[i, j] for a float64 (n, m) array, NaN when the row holds a NaN (as numpy's
    `min`); m >= 1."""
    for i in range(rows.shape[0]):
        m = rows[i, 0]
        for j in range(1, rows.shape[1]):
            v = rows[i, j]
            if v < m or np.isnan(v):
                m = v
        out[i] = m


def min_over_axes(values: np.ndarray, axes: tuple) -> np.ndarray:
    """`values.min(axis=axes)`, the same numbers; one pass in Numba when `axes` are the trailing axes of a C-ordered
    float64 array (the belief axes of a BA-FRS solution, several times faster than numpy's reduction over a short
    contiguous axis).

    Parameters
    ----------
    values : numpy.ndarray
        The array to minimise.
    axes : tuple of int
        The axes to minimise over.

    Returns
    -------
    numpy.ndarray
        The minimum, of the shape of `values` without `axes`.
    """
    nd = values.ndim
    k = len(axes)
    trailing = k > 0 and tuple(sorted(axes)) == tuple(range(nd - k, nd))
    if not trailing or values.dtype != np.float64 or not values.flags.c_contiguous or values.size == 0:
        return values.min(axis=axes)
    lead = values.shape[:nd - k]
    rows = values.reshape(int(np.prod(lead, dtype=np.int64)), -1)
    out = np.empty(rows.shape[0])
    _row_min(rows, out)
    return out.reshape(lead)


def is_projection(grid, times, values, dims) -> bool:
    """Whether `values` is the projection of T = len(`times`) value functions on a grid of more than two axes onto
    its two axes `dims`: shape (T, grid.shape[a], grid.shape[b]) with a < b the axes (`reach.Solution.projection`).

    Parameters
    ----------
    grid : reach.Grid
        The grid.
    times : numpy.ndarray, shape (T,)
        The output times, s.
    values : numpy.ndarray
        The values or their projection.
    dims : tuple of int
        Two distinct axes of the grid.

    Returns
    -------
    bool
        True for such a projection; False for anything else (on a 2-D grid the values are their own projection,
        and this is False).
    """
    a, b = sorted(dims)
    return grid.ndim > 2 and values.shape == (len(times), grid.shape[a], grid.shape[b])


class OccupancyFromGrid:
    """The constructors of `reach.Occupancy` that read a value function on a grid (a base class of it)."""

    @classmethod
    def from_values(cls, grid, times, values, dims=(0, 1), level: float = 0.0, margin: float = 0.0,
                    simplify: float = 0.0) -> Occupancy:
        """Sets {z : V(t, z) <= level} projected onto grid axes `dims` (a minimum over the others).

        `simplify` simplifies the polygons with that tolerance *after* buffering by it, so the result
        still contains the unsimplified set.

        Parameters
        ----------
        grid : reach.Grid
            The grid `values` lives on.
        times : array_like of float, shape (T,)
            Strictly increasing times (s) of the T value functions.
        values : array_like of float, shape (T, *grid.shape) or (T, grid.shape[a], grid.shape[b])
            The value function V at each time; the set is where V <= `level`. Or, on a grid of more than two
            axes, already its projection onto the axes a < b of `dims` (`reach.Solution.projection`): the
            minimum over the other axes, the two axes in the grid's order.
        dims : tuple of int, optional
            The two grid axes to project onto (default (0, 1), position x and y); V is minimised over the
            other axes. (1, 0) swaps the roles of x and y.
        level : float, optional
            The level defining the set (default 0).
        margin : float, optional
            Distance (m) every set is buffered outward (default 0).
        simplify : float, optional
            Simplification tolerance (m), applied after an extra buffer of the same size (default 0: none).

        Returns
        -------
        Occupancy
            One set per time (m), not truncated.

        Raises
        ------
        OccupancyError
            When `values` has neither shape or `dims` are not two distinct axes of the grid.
        """
        values = np.asarray(values)
        times = np.asarray(times, dtype=float).reshape(-1)
        dims = tuple(int(d) for d in dims)
        if len(dims) != 2 or len(set(dims)) != 2 or any(d < 0 or d >= grid.ndim for d in dims):
            raise OccupancyError(f"dims must name two distinct axes of a {grid.ndim}-D grid, got {dims}")
        if is_projection(grid, times, values, dims):  # already the minimum over the other axes
            proj = values
        else:
            if values.shape != (len(times),) + tuple(grid.shape):
                raise OccupancyError(f"values of shape {values.shape} do not match {len(times)} times on a grid "
                                     f"of shape {grid.shape} (nor are they its projection onto axes {dims})")
            others = tuple(d + 1 for d in range(grid.ndim) if d not in dims)
            proj = min_over_axes(values, others) if others else values
        if dims[0] > dims[1]:
            proj = np.swapaxes(proj, 1, 2)
        x, y = grid.axes[min(dims)], grid.axes[max(dims)]
        if dims[0] > dims[1]:
            x, y = y, x
        sets = [contour_set(x, y, proj[k], level=level) for k in range(len(times))]
        if margin > 0 or simplify > 0:
            sets = [grown_simplified(g, margin + simplify, simplify) for g in sets]
        return cls(times, sets)

    @classmethod
    def first_edge_time(cls, grid, times, values, dims=(0, 1), level: float = 0.0,
                        cells: int = EDGE_CELLS) -> float | None:
        """The first of `times` (s) at which {z : V(t, z) <= level}, projected onto axes `dims`, reaches the edge
        of the grid (a node within `cells` cells of a non-periodic end of a `dims` axis lies in it), or None.

        The other axes (beliefs) are minimised over and are no edge.

        Parameters
        ----------
        grid : reach.Grid
            The grid `values` lives on.
        times : array_like of float, shape (T,)
            The times (s) of the T value functions.
        values : array_like of float, shape (T, *grid.shape) or (T, grid.shape[a], grid.shape[b])
            The value function V at each time, or its projection onto the two axes a < b of `dims` (see
            `from_values`).
        dims : tuple of int, optional
            The grid axes whose ends are edges (default (0, 1), position x and y).
        level : float, optional
            The level defining the set (default 0).
        cells : int, optional
            How many cells from a non-periodic end count as the edge (default `EDGE_CELLS` = 2).

        Returns
        -------
        float or None
            The first such time (s), or None when the set never reaches the edge.

        Raises
        ------
        OccupancyError
            When `values` does not match the grid's shape.
        """
        hit = edge_contact(grid, values, dims, level, cells)
        k = np.flatnonzero(hit)
        return float(np.asarray(times, dtype=float).reshape(-1)[k[0]]) if len(k) else None
