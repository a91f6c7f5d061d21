"""Time-indexed occupancy sets: the hand-over from a predictor to a planner.

An `Occupancy` holds increasing times (seconds, world clock) and one shapely geometry per time
(Polygon or MultiPolygon, holes allowed, possibly empty), in metres in the world frame, and `truncated_from`:
None, or the first time (s) from which its sets were cut by the edge of the grid they were computed on (they
may then be smaller than where the person can be, so they are not safe to plan against from that time on).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import shapely
from contourpy import FillType, contour_generator
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

from .errors import OccupancyError, SettingsError, TruncatedPredictionError

_TIME_TOL = 1e-9
#: A predicted set counts as reaching the edge of its grid when a grid node at most this many cells from the
#: boundary of the (x, y) grid lies in the set (periodic axes have no edge).
EDGE_CELLS = 2


def _as_polygonal(geom: BaseGeometry) -> BaseGeometry:
    """Keep only the areal part of a geometry (a union may return collections)."""
    if geom.is_empty:
        return Polygon()
    if isinstance(geom, (Polygon, MultiPolygon)):
        return geom
    parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, (Polygon, MultiPolygon)) and not g.is_empty]
    if not parts:
        return Polygon()
    return shapely.union_all(parts)


class Occupancy:
    """Sets occupied at given times: `times` (T,) increasing seconds, `sets` a list of T shapely geometries.

    `at(t)` returns the set at an output time, and between two output times the union of the two
    neighbouring sets (conservative for sets that move or grow continuously between them).
    `truncated_from` (s, or None): the sets from that time on were cut by a grid edge (see `is_truncated_by`).

    Parameters
    ----------
    times : array_like of float, shape (T,)
        Strictly increasing, finite times (s, world clock); at least one.
    sets : sequence of shapely.geometry.base.BaseGeometry
        One geometry per time (metres, world frame). Invalid geometries are repaired with
        `shapely.make_valid`, and only their areal part (Polygon / MultiPolygon) is kept.
    truncated_from : float or None, optional
        The first time (s) from which the sets were cut by the edge of the grid they were computed on;
        None (the default) when they were never cut.

    Attributes
    ----------
    times : numpy.ndarray, shape (T,)
        The times (s).
    sets : list of shapely.geometry.base.BaseGeometry
        The T polygonal sets (m).
    truncated_from : float or None
        As passed (s).

    Raises
    ------
    OccupancyError
        When the numbers of times and sets differ, there is no time, the times are not finite and strictly
        increasing, a set is not a shapely geometry, or `truncated_from` is not a finite time.
    """

    def __init__(self, times, sets, truncated_from: float | None = None):
        times = np.asarray(times, dtype=float).reshape(-1)
        sets = list(sets)
        if len(times) != len(sets):
            raise OccupancyError(f"{len(times)} times but {len(sets)} sets")
        if len(times) == 0:
            raise OccupancyError("an occupancy needs at least one time")
        if not np.all(np.isfinite(times)):
            raise OccupancyError(f"times must be finite, got {times}")
        if np.any(np.diff(times) <= 0):
            raise OccupancyError(f"times must be strictly increasing, got {times}")
        for i, g in enumerate(sets):
            if not isinstance(g, BaseGeometry):
                raise OccupancyError(f"set {i} is a {type(g).__name__}, not a shapely geometry")
        if truncated_from is not None:
            try:
                truncated_from = float(truncated_from)
            except (TypeError, ValueError):
                raise OccupancyError(f"truncated_from must be a time in seconds or None, got {truncated_from!r}") \
                    from None
            if not np.isfinite(truncated_from):
                raise OccupancyError(f"truncated_from must be finite, got {truncated_from!r}")
        self.truncated_from = truncated_from
        self.times = times
        self.sets = [_as_polygonal(shapely.make_valid(g)) if not g.is_valid else _as_polygonal(g) for g in sets]
        self._between = lru_cache(maxsize=256)(self._union_pair)

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_values(cls, grid, times, values, dims=(0, 1), level: float = 0.0, margin: float = 0.0,
                    simplify: float = 0.0) -> "Occupancy":
        """Sets {z : V(t, z) <= level} projected onto grid axes `dims` (a minimum over the others).

        `simplify` simplifies the polygons with that tolerance *after* buffering by it, so the result
        still contains the unsimplified set.

        Parameters
        ----------
        grid : reach.Grid
            The grid `values` lives on.
        times : array_like of float, shape (T,)
            Strictly increasing times (s) of the T value functions.
        values : array_like of float, shape (T, *grid.shape)
            The value function V at each time; the set is where V <= `level`.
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
            When `values` does not have shape (T, *grid.shape) or `dims` are not two distinct axes of the grid.
        """
        values = np.asarray(values)
        times = np.asarray(times, dtype=float).reshape(-1)
        if values.shape != (len(times),) + tuple(grid.shape):
            raise OccupancyError(f"values of shape {values.shape} do not match {len(times)} times on a grid "
                                 f"of shape {grid.shape}")
        dims = tuple(int(d) for d in dims)
        if len(dims) != 2 or len(set(dims)) != 2 or any(d < 0 or d >= grid.ndim for d in dims):
            raise OccupancyError(f"dims must name two distinct axes of a {grid.ndim}-D grid, got {dims}")
        others = tuple(d + 1 for d in range(grid.ndim) if d not in dims)
        proj = values.min(axis=others) if others else values
        if dims[0] > dims[1]:
            proj = np.swapaxes(proj, 1, 2)
        x, y = grid.axes[min(dims)], grid.axes[max(dims)]
        if dims[0] > dims[1]:
            x, y = y, x
        sets = [contour_set(x, y, proj[k], level=level) for k in range(len(times))]
        if margin > 0 or simplify > 0:
            sets = [_grow(g, margin + simplify, simplify) for g in sets]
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
        values : array_like of float, shape (T, *grid.shape)
            The value function V at each time.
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

    def replace_sets(self, sets) -> "Occupancy":
        """A new occupancy on the same times with other `sets` (one per time), keeping `truncated_from`.

        Parameters
        ----------
        sets : sequence of shapely.geometry.base.BaseGeometry
            One geometry (m) per time of this occupancy.

        Returns
        -------
        Occupancy
            The new occupancy.

        Raises
        ------
        OccupancyError
            When the number of sets differs from the number of times, or a set is not a shapely geometry.
        """
        return Occupancy(self.times, sets, self.truncated_from)

    def is_truncated_by(self, t: float) -> bool:
        """Whether the sets were cut by a grid edge at some time up to t (s): `truncated_from` <= t.

        Parameters
        ----------
        t : float
            The time (s); a tolerance of 1e-9 s applies.

        Returns
        -------
        bool
            True when `truncated_from` is not None and is at most `t`; the sets from then on may be smaller than
            where the person can be, so they are not safe to plan against.
        """
        return self.truncated_from is not None and self.truncated_from <= float(t) + _TIME_TOL

    @classmethod
    def from_disks(cls, times, centers, radii) -> "Occupancy":
        """Disks of radius radii[k] (metres) around centers[k]: a synthetic occupancy.

        Parameters
        ----------
        times : array_like of float, shape (T,)
            Strictly increasing times (s).
        centers : array_like of float, shape (T, 2)
            Disk centres (m).
        radii : float or array_like of float, shape (T,)
            Disk radii (m), finite and non-negative; a scalar applies to every time. A radius of 0 gives an
            empty set. Disks are polygons with 32 segments per quarter circle circumscribed about the true
            circle (`circumscribed_disk`): each contains its disk, and exceeds it by at most 0.03 % of the radius.

        Returns
        -------
        Occupancy
            One disk per time, not truncated.

        Raises
        ------
        OccupancyError
            When a radius is negative or not finite, the times are not strictly increasing, or the centres or
            radii are not one per time.
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        centers = np.asarray(centers, dtype=float)
        if centers.size != 2 * len(times):
            raise OccupancyError(f"centers must be {len(times)} (x, y) pairs, one per time, got shape {centers.shape}")
        centers = centers.reshape(len(times), 2)
        radii = np.asarray(radii, dtype=float)
        if radii.ndim > 0 and radii.size != len(times):
            raise OccupancyError(f"radii must be one number or {len(times)}, one per time, got shape {radii.shape}")
        radii = np.broadcast_to(radii.reshape(-1) if radii.ndim else radii, times.shape)
        if np.any(radii < 0) or not np.all(np.isfinite(radii)):
            raise OccupancyError(f"disk radii must be finite and non-negative, got {radii}")
        sets = [circumscribed_disk(c, r) if r > 0 else Polygon() for c, r in zip(centers, radii)]
        return cls(times, sets)

    @classmethod
    def static(cls, geometry: BaseGeometry, t0: float = 0.0, t1: float = 1e9) -> "Occupancy":
        """The same geometry over [t0, t1].

        Parameters
        ----------
        geometry : shapely.geometry.base.BaseGeometry
            The set (m), e.g. a fixed obstacle.
        t0 : float, optional
            Start time (s), default 0.
        t1 : float, optional
            End time (s), default 1e9; must be greater than `t0`.

        Returns
        -------
        Occupancy
            Two times, `t0` and `t1`, with `geometry` at both (so at every time between).
        """
        return cls([t0, t1], [geometry, geometry])

    # -- queries ------------------------------------------------------------------------------
    @property
    def t_start(self) -> float:
        return float(self.times[0])

    @property
    def t_end(self) -> float:
        return float(self.times[-1])

    def covers(self, t: float) -> bool:
        """Whether t lies in [times[0], times[-1]].

        Parameters
        ----------
        t : float
            The time (s); a tolerance of 1e-9 s applies at both ends.

        Returns
        -------
        bool
            True when `at(t)` is defined.
        """
        return self.times[0] - _TIME_TOL <= t <= self.times[-1] + _TIME_TOL

    def _union_pair(self, i: int) -> BaseGeometry:
        return _as_polygonal(shapely.union(self.sets[i], self.sets[i + 1]))

    def at(self, t: float) -> BaseGeometry:
        """The occupied set at time t (seconds): exact at output times, the union of the neighbours between.

        Parameters
        ----------
        t : float
            The time (s), within [times[0], times[-1]] (tolerance 1e-9 s).

        Returns
        -------
        shapely.geometry.base.BaseGeometry
            The set (m): `sets[k]` when t is output time k, otherwise the union of the sets at the two output
            times around t (conservative for sets that move or grow continuously between them).

        Raises
        ------
        OccupancyError
            When `t` lies outside the occupancy's time range.
        """
        t = float(t)
        if not self.covers(t):
            raise OccupancyError(f"time {t} is outside the occupancy's range [{self.t_start}, {self.t_end}]")
        i = int(np.searchsorted(self.times, t))
        if i < len(self.times) and abs(self.times[i] - t) <= _TIME_TOL:
            return self.sets[i]
        if i > 0 and abs(self.times[i - 1] - t) <= _TIME_TOL:
            return self.sets[i - 1]
        i = min(max(i, 1), len(self.times) - 1)
        return self._between(i - 1)

    def contains(self, points, t: float) -> np.ndarray:
        """Whether each point lies in the set at time t (boundary counts as inside).

        Parameters
        ----------
        points : array_like of float, shape (N, 2)
            Points (m); a single point of shape (2,) is accepted.
        t : float
            The time (s), as in `at`.

        Returns
        -------
        numpy.ndarray of bool, shape (N,)
            True for the points in `at(t)`; all False when that set is empty.

        Raises
        ------
        OccupancyError
            When `t` lies outside the occupancy's time range.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        g = self.at(t)
        if g.is_empty:
            return np.zeros(len(pts), dtype=bool)
        return shapely.intersects_xy(g, pts[:, 0], pts[:, 1])

    def distance(self, points, t: float) -> np.ndarray:
        """Euclidean distance (metres) from each point to the set at time t; 0 inside; inf when empty.

        Parameters
        ----------
        points : array_like of float, shape (N, 2)
            Points (m); a single point of shape (2,) is accepted.
        t : float
            The time (s), as in `at`.

        Returns
        -------
        numpy.ndarray of float, shape (N,)
            The distances (m) to `at(t)`.

        Raises
        ------
        OccupancyError
            When `t` lies outside the occupancy's time range.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        g = self.at(t)
        if g.is_empty:
            return np.full(len(pts), np.inf)
        return shapely.distance(g, shapely.points(pts))

    def areas(self) -> np.ndarray:
        """Area (m^2) of each set.

        Returns
        -------
        numpy.ndarray of float, shape (T,)
            `sets[k].area` for each output time k (m^2).
        """
        return np.array([g.area for g in self.sets])

    def buffer(self, distance: float) -> "Occupancy":
        """Every set grown by `distance` metres (a robot radius, a safety margin).

        Parameters
        ----------
        distance : float
            The buffer distance (m); empty sets stay empty.

        Returns
        -------
        Occupancy
            The grown sets on the same times, with the same `truncated_from`. For a positive distance each
            polygon contains the exact grown set (every point within `distance` of the set): its round corners
            are circumscribed (`grown`), never cut inside the arcs.
        """
        return Occupancy(self.times, [grown(g, distance) for g in self.sets], self.truncated_from)

    def shifted_time(self, dt: float) -> "Occupancy":
        """The same sets `dt` seconds later (`truncated_from` shifted with them).

        Parameters
        ----------
        dt : float
            The time shift (s); negative shifts earlier.

        Returns
        -------
        Occupancy
            The sets at `times + dt`, truncated from `truncated_from + dt` (or not truncated).
        """
        cut = None if self.truncated_from is None else self.truncated_from + dt
        return Occupancy(self.times + dt, self.sets, cut)

    def union(self, other: "Occupancy") -> "Occupancy":
        """Pointwise union with another occupancy on the same times; truncated from the earlier of the two
        `truncated_from` (a union is only as complete as its least complete part).

        Parameters
        ----------
        other : Occupancy
            An occupancy with the same times (compared with `numpy.allclose`).

        Returns
        -------
        Occupancy
            The union of the sets at each time.

        Raises
        ------
        OccupancyError
            When the two occupancies are not on the same times.
        """
        if len(other.times) != len(self.times) or not np.allclose(other.times, self.times):
            raise OccupancyError("union needs occupancies on the same times")
        cuts = [c for c in (self.truncated_from, other.truncated_from) if c is not None]
        return Occupancy(self.times, [_as_polygonal(shapely.union(a, b)) for a, b in zip(self.sets, other.sets)],
                         min(cuts) if cuts else None)

    def bounds(self) -> tuple:
        """The bounding box of every non-empty set over all times.

        Returns
        -------
        tuple of float
            (xmin, ymin, xmax, ymax) in metres; four NaN when every set is empty.
        """
        b = np.array([g.bounds for g in self.sets if not g.is_empty])
        if len(b) == 0:
            return (np.nan,) * 4
        return (b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max())

    def __len__(self):
        return len(self.times)

    def __repr__(self):
        cut = "" if self.truncated_from is None else f", truncated from {self.truncated_from:g} s"
        return f"Occupancy({len(self.times)} times in [{self.t_start:g}, {self.t_end:g}] s{cut})"

    # -- serialisation (no pickle) --------------------------------------------------------------
    def to_dict(self) -> dict:
        """A JSON-ready dict, exact.

        WKB stores every coordinate as a binary double, so `from_dict(to_dict())` gives back the same
        geometries bit for bit (WKT text would round them).

        Returns
        -------
        dict
            {"times": [...] (s), "wkb": [hex WKB string of each set], "truncated_from": s or None}.
        """
        return {"times": self.times.tolist(), "wkb": [shapely.to_wkb(g, hex=True) for g in self.sets],
                "truncated_from": self.truncated_from}

    @classmethod
    def from_dict(cls, d: dict) -> "Occupancy":
        """The inverse of `to_dict`.

        Also reads the older layout with WKT strings under "wkt" (coordinates as rounded when it was written);
        a dict without "truncated_from" is not truncated.

        Parameters
        ----------
        d : dict
            {"times": [...] (s), "wkb": [hex WKB strings]} or {"times": ..., "wkt": [WKT strings]}, optionally
            with "truncated_from" (s or None).

        Returns
        -------
        Occupancy
            The occupancy the dict describes.

        Raises
        ------
        OccupancyError
            Naming the problem, for a dict that is neither layout or holds a set that cannot be parsed (and for
            times or sets the `Occupancy` constructor rejects).
        """
        if not isinstance(d, dict) or "times" not in d or not ("wkb" in d or "wkt" in d):
            keys = sorted(d) if isinstance(d, dict) else type(d).__name__
            raise OccupancyError(f"an occupancy dict needs 'times' and 'wkb' (or the older 'wkt'), got {keys}")
        kind, parse = ("wkb", shapely.from_wkb) if "wkb" in d else ("wkt", shapely.from_wkt)
        texts = d[kind]
        if not isinstance(texts, (list, tuple)):
            raise OccupancyError(f"occupancy '{kind}' must be a list of strings, got {type(texts).__name__}")
        sets = []
        for i, text in enumerate(texts):
            try:
                sets.append(parse(text))
            except (shapely.errors.ShapelyError, TypeError, ValueError) as exc:
                raise OccupancyError(f"occupancy '{kind}'[{i}] is not a valid {kind.upper()} geometry "
                                     f"({str(text)[:40]!r}: {exc})") from None
        return cls(d["times"], sets, d.get("truncated_from"))


def edge_contact(grid, values, dims=(0, 1), level: float = 0.0, cells: int = EDGE_CELLS) -> np.ndarray:
    """Per time, whether {V <= level} reaches the edge of the grid over axes `dims`: (T,) bool.

    values (T, *grid.shape). A time counts when any node at most `cells` cells from a non-periodic end of one of
    the `dims` axes has V <= level (for every value of the other axes). Such a set may have been cut by the
    grid: the level-set solution is not a prediction beyond the grid, so the true set may extend past it.
    """
    values = np.asarray(values)
    if values.ndim != grid.ndim + 1 or values.shape[1:] != tuple(grid.shape):
        raise OccupancyError(f"values of shape {values.shape} do not match a grid of shape {grid.shape}")
    cells = int(cells)
    hit = np.zeros(values.shape[0], dtype=bool)
    for d in dims:
        if grid.periodic[d]:
            continue
        n = grid.shape[d]
        band = np.r_[0:min(cells + 1, n), max(n - cells - 1, 0):n]
        sub = np.take(values, band, axis=d + 1)
        hit |= (sub <= level).reshape(values.shape[0], -1).any(axis=1)
    return hit


def window_pad(pad: float, cell: float, spread_cells: float = 0.0) -> float:
    """The pad (m) an automatic window adds around the farthest reachable point: `pad`, but at least
    EDGE_CELLS + 1/2 + `spread_cells` cells of size `cell` (m), so that a set reaching no farther than
    `spread_cells` cells beyond that point never comes within EDGE_CELLS cells of the window's edge."""
    return max(float(pad), (EDGE_CELLS + 0.5 + float(spread_cells)) * float(cell))


#: What a predictor may do when its set reaches the edge of its grid (see `apply_edge_policy`).
ON_EDGE_CHOICES = ("raise", "mark")


def check_on_edge(on_edge) -> str:
    """`on_edge` checked: "raise" or "mark"; SettingsError otherwise."""
    if on_edge not in ON_EDGE_CHOICES:
        raise SettingsError(f"on_edge must be one of {ON_EDGE_CHOICES}, got {on_edge!r}")
    return on_edge


def apply_edge_policy(occupancy: "Occupancy", edge_time: float | None, grid, on_edge: str,
                      who: str) -> "Occupancy":
    """Apply a predictor's `on_edge` choice to its `occupancy` whose set first reached the grid's edge at
    `edge_time` (s; None: never).

    "raise": a TruncatedPredictionError naming the time and the (x, y) bounds of `grid` (its axes 0 and 1);
    "mark": the occupancy with `truncated_from` = the earlier of `edge_time` and its own `truncated_from`.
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


def _grow(g: BaseGeometry, distance: float, simplify: float) -> BaseGeometry:
    if g.is_empty:
        return g
    out = grown(g, distance, quad_segs=8) if distance > 0 else g
    if simplify > 0:
        out = _as_polygonal(shapely.make_valid(out.simplify(simplify, preserve_topology=True)))
    return out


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
    """
    z = np.asarray(z, dtype=float)
    if not np.any(z <= level):
        return Polygon()
    zt = np.ascontiguousarray(z.T)  # contourpy wants z[y, x]
    lower = float(min(zt.min(), level) - 1.0)
    gen = contour_generator(np.asarray(x, float), np.asarray(y, float), zt, fill_type=FillType.OuterOffset,
                            name="serial")
    points, offsets = gen.filled(lower, level)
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
    return _as_polygonal(shapely.union_all(polys))


#: Segments per quarter circle of the polygons standing for disks and round buffers.
DISK_QUAD_SEGS = 32


def circumscription_factor(quad_segs: int = DISK_QUAD_SEGS) -> float:
    """The factor by which a radius grows so that a polygon of `quad_segs` segments per quarter circle, its
    vertices on the grown circle, contains the circle: 1 / cos(pi / (4 quad_segs)), times (1 + 1e-9) so the
    tangent points lie strictly inside whatever the rounding of the vertices (1.0003 for 32 segments)."""
    return (1.0 + 1e-9) / float(np.cos(np.pi / (4 * int(quad_segs))))


def circumscribed_disk(center, radius: float, quad_segs: int = DISK_QUAD_SEGS) -> Polygon:
    """The regular polygon of 4 quad_segs sides circumscribed about the disk of `radius` (m) around `center`
    (x, y in m): it contains the disk and exceeds it by at most radius (1 / cos(pi / (4 quad_segs)) - 1)."""
    c = np.asarray(center, dtype=float).reshape(2)
    return Point(float(c[0]), float(c[1])).buffer(float(radius) * circumscription_factor(quad_segs),
                                                  quad_segs=int(quad_segs))


def grown(geom: BaseGeometry, distance: float, quad_segs: int = 16) -> BaseGeometry:
    """`geom` buffered by `distance` (m) so that the polygon contains the exact grown set (for distance > 0).

    shapely (GEOS) draws a round join with vertices on the circle of the buffer distance and chords inside it;
    a join of angle A gets round(A / q) chords, q = pi / (2 quad_segs), so one chord spans up to 1.5 q (a join
    narrower than q / 2 gets a single chord), and a plain buffer is smaller than the grown set by up to
    distance (1 - cos(0.75 q)). Buffering by distance / cos(0.75 q) puts every chord at least `distance` from
    the set (0.27 % more for the default 16). Empty geometries stay empty; a distance <= 0 is a plain buffer
    (0: the geometry itself).
    """
    if geom.is_empty or distance == 0:
        return geom
    if distance < 0:
        return geom.buffer(distance, quad_segs=int(quad_segs))
    factor = (1.0 + 1e-9) / float(np.cos(0.75 * np.pi / (2 * int(quad_segs))))
    return geom.buffer(float(distance) * factor, quad_segs=int(quad_segs))
