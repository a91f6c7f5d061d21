"""Time-indexed occupancy sets: the hand-over from a predictor to a planner.

An `Occupancy` holds increasing times (seconds, world clock) and one shapely geometry per time
(Polygon or MultiPolygon, holes allowed, possibly empty), in metres in the world frame, and `truncated_from`:
None, or the first time (s) from which its sets were cut by the edge of the grid they were computed on (they
may then be smaller than where the person can be, so they are not safe to plan against from that time on).

The constructors from a value function on a grid (`Occupancy.from_values`, `Occupancy.first_edge_time`) live in
`reach.occupancy_from_grid`, the exact dict form (`to_dict`, `from_dict`) in `reach.occupancy_serialisation`;
`Occupancy` inherits both.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from .circumscribed import circumscribed_disk, grown
from .errors import OccupancyError
from .occupancy_from_grid import OccupancyFromGrid
from .occupancy_serialisation import OccupancySerialisation
from .polygonal import as_polygonal

_TIME_TOL = 1e-9


class Occupancy(OccupancyFromGrid, OccupancySerialisation):
    """Sets occupied at given times: `times` (T,) increasing seconds, `sets` a list of T shapely geometries.

    `at(t)` returns the set at an output time, and between two output times the union of the two
    neighbouring sets (conservative for sets that move or grow continuously between them).
    `truncated_from` (s, or None): the sets from that time on were cut by a grid edge (see `is_truncated_by`).
    Built from a value function with `from_values`; stored exactly with `to_dict` / `from_dict`.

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
        self.sets = [as_polygonal(shapely.make_valid(g)) if not g.is_valid else as_polygonal(g) for g in sets]
        self._between = lru_cache(maxsize=256)(self._union_pair)

    # -- construction (from grid values: `OccupancyFromGrid`) -------------------------------------
    def replace_sets(self, sets) -> Occupancy:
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
    def from_disks(cls, times, centers, radii) -> Occupancy:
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
    def static(cls, geometry: BaseGeometry, t0: float = 0.0, t1: float = 1e9) -> Occupancy:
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
        """The first output time (s)."""
        return float(self.times[0])

    @property
    def t_end(self) -> float:
        """The last output time (s)."""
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
        return as_polygonal(shapely.union(self.sets[i], self.sets[i + 1]))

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

    def buffer(self, distance: float) -> Occupancy:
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

    def shifted_time(self, dt: float) -> Occupancy:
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

    def union(self, other: Occupancy) -> Occupancy:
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
        return Occupancy(self.times, [as_polygonal(shapely.union(a, b)) for a, b in zip(self.sets, other.sets)],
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
