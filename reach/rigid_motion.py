"""Rigid motions and outward growth of shapely geometries: how a canonical table entry of the symmetry cache
(`reach.cache`) becomes the prediction at a position and heading."""
from __future__ import annotations

import math

import numpy as np
import shapely

from .circumscribed import grown


def grow(geoms, distance: float) -> list:
    """Each geometry grown outward by `distance` (m; none when 0), as a polygon containing the exact grown set
    (`reach.circumscribed.grown`); empty ones stay empty."""
    if distance <= 0:
        return list(geoms)
    return [g if g.is_empty else grown(g, distance, quad_segs=8) for g in geoms]


def rigid_motion(geoms, theta: float, offset) -> list:
    """Geometries rotated by theta (rad, counter-clockwise) about the origin, then translated by offset (m)."""
    c, s = math.cos(theta), math.sin(theta)
    m = np.array([[c, s], [-s, c]])  # row vectors: [x, y] @ m = [c x - s y, s x + c y]
    off = np.asarray(offset, dtype=float).reshape(1, 2)
    return list(shapely.transform(np.asarray(geoms, dtype=object), lambda xy: xy @ m + off))
