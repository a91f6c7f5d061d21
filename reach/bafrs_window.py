"""The automatic prediction window of the grid predictors: its axes snapped to the world lattice
(`window_axis`) and the smallest initial disk a window of a given spacing can hold (`check_initial_radius`)."""
from __future__ import annotations

import math

from .errors import ModelError


def check_initial_radius(r0: float, cell: float) -> None:
    """Raise when a disk of radius r0 (m) may hold no grid node of spacing `cell` (m): its set would be empty,
    and so would every prediction from it (an unsafe answer). r0 must be at least half a cell's diagonal."""
    if r0 < cell * math.sqrt(2.0) / 2.0:
        raise ModelError(f"r0 = {r0} m is smaller than half the diagonal of a {cell} m cell "
                         f"({cell * math.sqrt(2.0) / 2.0:.4g} m): the initial disk may hold no grid node and the "
                         f"prediction would be empty; raise r0 or refine the cell")


def window_axis(center: float, half_width: float, cell: float):
    """A grid axis of spacing `cell` covering [center - half_width, center + half_width], snapped to the
    world lattice (multiples of cell) so that predictions at nearby positions share grid points."""
    lo = math.floor((center - half_width) / cell) * cell
    hi = math.ceil((center + half_width) / cell) * cell
    n = round((hi - lo) / cell) + 1
    return lo, hi, n

