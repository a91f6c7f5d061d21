"""One validated planning query (`Problem`): the robot state, the goal, the static obstacles and the people's
predicted occupancies, checked by `make_problem` with an error naming the offending value."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from reach import Occupancy

from .errors import PlannerError
from .robot import DubinsCar


@dataclass(frozen=True, eq=False)
class Problem:
    """One validated planning query: state (4,), goal (2,), obstacles, their union, humans, t0 (s)."""

    state: np.ndarray
    goal: np.ndarray
    obstacles: tuple
    obstacle_union: BaseGeometry
    humans: tuple
    t0: float


def _check_polygon(geom, index: int) -> BaseGeometry:
    if not isinstance(geom, (Polygon, MultiPolygon)):
        raise PlannerError(f"obstacle {index} must be a shapely Polygon or MultiPolygon, got {type(geom).__name__}: "
                           f"{geom!r}")
    if geom.is_empty:
        raise PlannerError(f"obstacle {index} is an empty polygon")
    coords = shapely.get_coordinates(geom)
    if not np.all(np.isfinite(coords)):
        raise PlannerError(f"obstacle {index} has non-finite coordinates: {geom.wkt[:120]}")
    if not geom.is_valid:
        raise PlannerError(f"obstacle {index} is not a valid polygon ({shapely.is_valid_reason(geom)}): "
                           f"{geom.wkt[:120]}")
    if geom.area <= 0:
        raise PlannerError(f"obstacle {index} has zero area: {geom.wkt[:120]}")
    return geom


def make_problem(robot: DubinsCar, state, goal, obstacles=(), humans=(), t0: float = 0.0) -> Problem:
    """Validate a planning query; raises PlannerError naming the offending value.

    state (x, y, heading, speed) with speed in [0, v_max]; goal (x, y); obstacles: shapely polygons (a single
    geometry is accepted too); humans: `reach.Occupancy` objects (a single one is accepted too); t0 seconds.
    """
    x = robot.check_state(state, with_speed=True)
    try:
        g = np.asarray(goal, dtype=float)
    except (TypeError, ValueError):
        raise PlannerError(f"goal must be (x, y) numbers, got {goal!r}") from None
    if g.shape != (2,) or not np.all(np.isfinite(g)):
        raise PlannerError(f"goal must be a finite (x, y) pair, got {goal!r}")
    if isinstance(obstacles, BaseGeometry):
        obstacles = [obstacles]
    obstacles = tuple(_check_polygon(o, i) for i, o in enumerate(obstacles))
    if isinstance(humans, Occupancy):
        humans = [humans]
    humans = tuple(humans)
    for i, h in enumerate(humans):
        if not isinstance(h, Occupancy):
            raise PlannerError(f"human {i} must be a reach.Occupancy, got {type(h).__name__}: {h!r}")
    try:
        t0 = float(t0)
    except (TypeError, ValueError):
        raise PlannerError(f"t0 must be a number of seconds, got {t0!r}") from None
    if not math.isfinite(t0):
        raise PlannerError(f"t0 must be finite, got {t0!r}")
    union = shapely.union_all(obstacles) if obstacles else Polygon()
    return Problem(x, g, obstacles, union, humans, t0)
