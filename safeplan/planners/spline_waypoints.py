"""The waypoint grid of the spline planner's candidates: a polar grid of end points in the robot's frame with
end headings binned around the heading of the circular arc through each point."""
from __future__ import annotations

import math

import numpy as np


def waypoint_grid(reach: float, n_distance: int, n_bearing: int, n_heading: int,
                  max_bearing: float = 0.5 * math.pi, heading_spread: float = math.pi / 4) -> np.ndarray:
    """Waypoints (M, 3) = (x, y, heading) in the robot's frame (metres, radians), M = n_distance n_bearing n_heading.

    Positions on a polar grid: distances reach / n_distance .. reach, bearings in [-max_bearing, max_bearing];
    headings 2 * bearing (the heading at the end of the circular arc through the point) plus offsets in
    [-heading_spread, heading_spread]. Binning headings around the arc heading keeps most candidates
    dynamically feasible; a plain (x, y, heading) box wastes most of its candidates on loops.
    """
    ds = np.linspace(reach / n_distance, reach, n_distance)
    bs = np.linspace(-max_bearing, max_bearing, n_bearing)
    hs = np.linspace(-heading_spread, heading_spread, n_heading)
    d, b, h = np.meshgrid(ds, bs, hs, indexing="ij")
    return np.column_stack([(d * np.cos(b)).ravel(), (d * np.sin(b)).ravel(), (2 * b + h).ravel()])
