"""Polygons that contain the round sets they stand for: circumscribed disks and grown (buffered) sets.

shapely draws circles and round buffer joins with vertices on the circle and chords inside it, so a plain
polygon is slightly smaller than the disk or the grown set. The functions here enlarge the radius just enough
that every chord lies outside the exact round set: a predicted set is never smaller than the truth.
"""
from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from .polygonal import as_polygonal

#: Segments per quarter circle of the polygons standing for disks and round buffers.
DISK_QUAD_SEGS = 32


def circumscription_factor(quad_segs: int = DISK_QUAD_SEGS) -> float:
    """The factor by which a radius grows so that a polygon of `quad_segs` segments per quarter circle, its
    vertices on the grown circle, contains the circle.

    Parameters
    ----------
    quad_segs : int, optional
        Segments per quarter circle (default `DISK_QUAD_SEGS` = 32).

    Returns
    -------
    float
        1 / cos(pi / (4 quad_segs)), times (1 + 1e-9) so the tangent points lie strictly inside whatever the
        rounding of the vertices (1.0003 for 32 segments).
    """
    return (1.0 + 1e-9) / float(np.cos(np.pi / (4 * int(quad_segs))))


def circumscribed_disk(center, radius: float, quad_segs: int = DISK_QUAD_SEGS) -> Polygon:
    """The regular polygon of 4 quad_segs sides circumscribed about a disk.

    Parameters
    ----------
    center : array_like of float, shape (2,)
        The disk's centre (x, y) (m).
    radius : float
        The disk's radius (m).
    quad_segs : int, optional
        Segments per quarter circle (default `DISK_QUAD_SEGS` = 32).

    Returns
    -------
    shapely.geometry.Polygon
        A polygon that contains the disk and exceeds it by at most radius (1 / cos(pi / (4 quad_segs)) - 1) (m).
    """
    c = np.asarray(center, dtype=float).reshape(2)
    return Point(float(c[0]), float(c[1])).buffer(float(radius) * circumscription_factor(quad_segs),
                                                  quad_segs=int(quad_segs))


def grown(geom: BaseGeometry, distance: float, quad_segs: int = 16) -> BaseGeometry:
    """`geom` buffered by `distance` (m) so that the polygon contains the exact grown set (for distance > 0).

    shapely (GEOS) draws a round join with vertices on the circle of the buffer distance and chords inside it;
    a join of angle A gets round(A / q) chords, q = pi / (2 quad_segs), so one chord spans up to 1.5 q (a join
    narrower than q / 2 gets a single chord), and a plain buffer is smaller than the grown set by up to
    distance (1 - cos(0.75 q)). Buffering by distance / cos(0.75 q) puts every chord at least `distance` from
    the set (0.27 % more for the default 16).

    Parameters
    ----------
    geom : shapely.geometry.base.BaseGeometry
        The set (m).
    distance : float
        The growth (m); a distance <= 0 is a plain buffer (0: the geometry itself).
    quad_segs : int, optional
        Segments per quarter circle of the round joins (default 16).

    Returns
    -------
    shapely.geometry.base.BaseGeometry
        The grown set (m); empty geometries stay empty.
    """
    if geom.is_empty or distance == 0:
        return geom
    if distance < 0:
        return geom.buffer(distance, quad_segs=int(quad_segs))
    factor = (1.0 + 1e-9) / float(np.cos(0.75 * np.pi / (2 * int(quad_segs))))
    return geom.buffer(float(distance) * factor, quad_segs=int(quad_segs))


def grown_simplified(g: BaseGeometry, distance: float, simplify: float) -> BaseGeometry:
    """`g` grown by `distance` (m; `grown` with 8 segments per quarter circle) and then simplified with tolerance
    `simplify` (m; 0: not simplified), topology preserved.

    Simplifying moves the boundary by at most `simplify`, so with `distance` >= `simplify` the result still
    contains `g`. Empty geometries stay empty.

    Parameters
    ----------
    g : shapely.geometry.base.BaseGeometry
        The set (m).
    distance : float
        The growth (m); <= 0: not grown.
    simplify : float
        The simplification tolerance (m); <= 0: not simplified.

    Returns
    -------
    shapely.geometry.base.BaseGeometry
        The grown, simplified set (m), polygonal.
    """
    if g.is_empty:
        return g
    out = grown(g, distance, quad_segs=8) if distance > 0 else g
    if simplify > 0:
        out = as_polygonal(shapely.make_valid(out.simplify(simplify, preserve_topology=True)))
    return out
