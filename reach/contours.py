"""Sub-level sets of a value function on a 2-D grid as shapely polygons (contourpy filled contours)."""
from __future__ import annotations

import numpy as np
import shapely
from contourpy import (
    FillType,
    LineType,
    SerialContourGenerator,
    ZInterp,
    contour_generator,
)
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from .errors import GridError
from .polygonal import as_polygonal

#: build contourpy's serial generator directly for finite fields (False: through `contourpy.contour_generator`,
#: which also masks invalid values; the same contours)
DIRECT_GENERATOR = True


def _filled(x, y, zt, lower: float, upper: float):
    """contourpy's filled contours (OuterOffset) of zt[y, x] between `lower` and `upper`: (points, offsets).

    For a finite zt the serial generator is made directly with the arguments `contour_generator` gives it (no
    mask, no chunks), without the masked-array pass over zt that `contour_generator` makes to find invalid
    values; otherwise through `contour_generator`."""
    ny, nx = zt.shape
    if DIRECT_GENERATOR and ny >= 2 and nx >= 2 and len(x) == nx and len(y) == ny and np.isfinite(zt).all():
        xx, yy = np.meshgrid(x, y)
        gen = SerialContourGenerator(xx, yy, zt, None, corner_mask=True, line_type=LineType.Separate,
                                     fill_type=FillType.OuterOffset, quad_as_tri=False, z_interp=ZInterp.Linear,
                                     x_chunk_size=0, y_chunk_size=0)
    else:
        gen = contour_generator(x, y, zt, fill_type=FillType.OuterOffset, name="serial")
    return gen.filled(lower, upper)


def contour_set(x, y, z, level: float = 0.0) -> BaseGeometry:
    """The region {z <= level} of a 2-D field z as shapely geometry.

    Extracted with contourpy's filled contours (linear interpolation along cell edges); holes and
    several parts are kept. A region thinner than a cell, which yields no contour, is returned as the cell-sized
    squares around the grid nodes where z <= level, so it is never lost.

    Parameters
    ----------
    x : array_like of float, shape (nx,)
        Increasing node coordinates (m) along the first axis.
    y : array_like of float, shape (ny,)
        Increasing node coordinates (m) along the second axis.
    z : array_like of float, shape (nx, ny)
        The field at the nodes, 'ij' indexing: z[i, j] at (x[i], y[j]).
    level : float, optional
        The level (default 0).

    Returns
    -------
    shapely.geometry.base.BaseGeometry
        A Polygon or MultiPolygon (m); an empty Polygon when no node has z <= level.

    Raises
    ------
    GridError
        When z is not of shape (len(x), len(y)), or holds NaN (a node whose value is unknown can be neither
        inside nor outside the set; +-inf are allowed).
    """
    z = np.asarray(z, dtype=float)
    nx, ny = np.size(x), np.size(y)
    if z.shape != (nx, ny):
        raise GridError(f"contour_set: z has shape {z.shape}, expected (len(x), len(y)) = ({nx}, {ny})")
    nan = np.isnan(z)
    if nan.any():
        first = tuple(int(k) for k in np.argwhere(nan)[0])
        raise GridError(f"contour_set: z holds {int(nan.sum())} NaN value(s), the first at index {first}; "
                        f"the region z <= level needs a value at every node")
    if not np.any(z <= level):
        return Polygon()
    zt = np.ascontiguousarray(z.T)  # contourpy wants z[y, x]
    lower = float(min(zt.min(), level) - 1.0)
    points, offsets = _filled(np.asarray(x, float), np.asarray(y, float), zt, lower, level)
    polys = []
    for pts, offs in zip(points, offsets):
        rings = [pts[offs[j]:offs[j + 1]] for j in range(len(offs) - 1)]
        rings = [r for r in rings if len(r) >= 4]
        if not rings:
            continue
        p = Polygon(rings[0], rings[1:])
        if not p.is_valid:
            p = shapely.make_valid(p)
        polys.append(p)
    if not polys:
        # the set is thinner than a cell: keep the grid points themselves as tiny squares
        ix, iy = np.nonzero(z <= level)
        dx = (x[1] - x[0]) / 2 if len(x) > 1 else 1e-3
        dy = (y[1] - y[0]) / 2 if len(y) > 1 else 1e-3
        polys = [shapely.box(x[i] - dx, y[j] - dy, x[i] + dx, y[j] + dy) for i, j in zip(ix, iy)]
    return as_polygonal(shapely.union_all(polys))
