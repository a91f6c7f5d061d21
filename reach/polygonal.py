"""The areal part of a shapely geometry: what every occupancy set is reduced to (Polygon or MultiPolygon)."""
from __future__ import annotations

import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry


def as_polygonal(geom: BaseGeometry) -> BaseGeometry:
    """The areal part of a geometry (a union or an intersection may return a collection).

    Parameters
    ----------
    geom : shapely.geometry.base.BaseGeometry
        Any geometry (m).

    Returns
    -------
    shapely.geometry.base.BaseGeometry
        `geom` itself when it is a Polygon or MultiPolygon; otherwise the union of its Polygon and MultiPolygon
        parts (points and lines dropped); an empty Polygon when it has none.
    """
    if geom.is_empty:
        return Polygon()
    if isinstance(geom, (Polygon, MultiPolygon)):
        return geom
    parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, (Polygon, MultiPolygon)) and not g.is_empty]
    if not parts:
        return Polygon()
    return shapely.union_all(parts)
