"""Cruising candidates of the spline planner: splines that end at full speed and go on straight.

A spline that ends at rest (the family of Bansal et al.) slows down over its second half; replanned every
half second, the robot executes only the first part of each, so it never quite reaches full speed and needs
longer than the straight-line time in free space. A cruising candidate joins the current state to a waypoint
(x, y, heading) at the end speed `v_end` (the robot's v_max by default) and then drives straight on along the
waypoint's heading at that speed until the end of the horizon; it is checked over the whole horizon like
every candidate (the straight run too), so it is chosen only where that run is free.
"""
from __future__ import annotations

import math

import numpy as np

from .spline_waypoints import waypoint_grid

#: bins of the cruising waypoint grid: distances, bearings, heading offsets (8 x 13 x 8 = 832 candidates)
CRUISE_BINS = (8, 13, 8)


def cruise_waypoints(horizon: float, v_max: float, bins=CRUISE_BINS) -> np.ndarray:
    """Waypoints (M, 3) = (x, y, heading) of the cruising candidates, in the robot's frame (m, m, rad).

    A polar grid (`waypoint_grid`) out to 0.9 v_max horizon (the spline part needs some of the horizon to
    bend), bearings within +-pi/2, headings the arc heading +-pi/4.

    Parameters
    ----------
    horizon : float
        The planning horizon (s).
    v_max : float
        The robot's top speed (m/s).
    bins : tuple of int, optional
        (distances, bearings, heading offsets); default `CRUISE_BINS`.

    Returns
    -------
    numpy.ndarray of float, shape (M, 3)
        The waypoints, M = the product of `bins`.
    """
    n_distance, n_bearing, n_heading = (int(b) for b in bins)
    return waypoint_grid(0.9 * v_max * horizon, n_distance, n_bearing, n_heading, max_bearing=0.5 * math.pi)


def straight_on(end_xy, end_dir, v_end, offsets, duration) -> np.ndarray:
    """Positions (M, N+1, 2) after each spline's end: the end point plus v_end (t - t_f) along the end direction
    (zero before t_f).

    Parameters
    ----------
    end_xy : numpy.ndarray of float, shape (M, 2)
        The waypoints (m).
    end_dir : numpy.ndarray of float, shape (M, 2)
        Unit vectors of the end headings.
    v_end : numpy.ndarray of float, shape (M,)
        The end speeds (m/s).
    offsets : numpy.ndarray of float, shape (N+1,)
        The plan offsets (s).
    duration : numpy.ndarray of float, shape (M,)
        The spline durations t_f (s).

    Returns
    -------
    numpy.ndarray of float, shape (M, N+1, 2)
        The displacement beyond the waypoint (m) at each offset, to be added where the offset exceeds t_f.
    """
    run = np.maximum(offsets[None, :] - duration[:, None], 0.0) * v_end[:, None]
    return end_xy[:, None, :] + run[..., None] * end_dir[:, None, :]
