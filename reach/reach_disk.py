"""The exact full forward reachable set of a person of bounded speed: a disk, and every set clipped to it.

A person measured at `position` at time t0 inside a disk of radius r0, walking at most at `speed` (m/s), is at
time t inside the disk of radius r0 + speed (t - t0) around the measurement, whatever they intend: the exact
full FRS. Intersecting a prediction with it never removes a position the person can reach, and it removes the
outward margins a grid predictor adds where its set reaches that disk (the front of a BA-FRS, where the person
walks straight at full speed).
"""
from __future__ import annotations

import math

import numpy as np
import shapely

from .errors import ModelError
from .occupancy import Occupancy


def reach_disk(center, radius: float, quad_segs: int = 32):
    """A polygon containing the disk of `radius` (m) around `center` (x, y in m), no point of the disk cut.

    The regular polygon of 4 quad_segs sides circumscribed about the circle (its vertices at
    radius / cos(pi / (4 quad_segs))), so it exceeds the disk by at most radius (1 / cos(pi / (4 quad_segs)) - 1)
    (0.05 % of the radius for the default 32). A radius of zero gives the point's tiny polygon; a negative or
    non-finite radius is a `reach.ModelError`.
    """
    c = np.asarray(center, dtype=float).reshape(-1)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise ModelError(f"center must be two finite coordinates (m), got {center}")
    if not (np.isfinite(radius) and radius >= 0):
        raise ModelError(f"radius must be a non-negative number of metres, got {radius}")
    # (1 + 1e-9): the circle's tangent points are strictly inside, whatever the rounding of the vertices
    r = max(float(radius), 1e-12) / math.cos(math.pi / (4 * int(quad_segs))) * (1.0 + 1e-9)
    return shapely.Point(float(c[0]), float(c[1])).buffer(r, quad_segs=int(quad_segs))


def clip_to_reach(occupancy: Occupancy, position, r0: float, speed: float) -> Occupancy:
    """Each set of `occupancy` intersected with the disk of radius r0 + speed (t - t0) (m) around `position`.

    t0 is occupancy.times[0] (the measurement time); speed (m/s) is the person's top speed. The disk is the
    exact full FRS (`reach_disk`), so the clipped occupancy keeps every position the person can reach; empty
    sets stay empty. Returns a new `reach.Occupancy` with the same times and the same `truncated_from` (a set cut
    by a grid edge stays marked: clipping cannot restore what the grid lost).
    """
    if not (np.isfinite(r0) and r0 >= 0):
        raise ModelError(f"r0 must be a non-negative number of metres, got {r0}")
    if not (np.isfinite(speed) and speed >= 0):
        raise ModelError(f"speed must be a non-negative number (m/s), got {speed}")
    t0 = float(occupancy.times[0])
    sets = [g.intersection(reach_disk(position, r0 + speed * (float(t) - t0))) if not g.is_empty else g
            for t, g in zip(occupancy.times, occupancy.sets)]
    return occupancy.replace_sets(sets)
