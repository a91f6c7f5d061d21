"""The result of a solve: `Solution` (values at the output times, settings, statistics) and the outward margin
`default_margin` that its occupancy applies by default."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ReachError, SettingsError
from .grid import Grid
from .occupancy import Occupancy
from .settings import Settings


@dataclass
class Solution:
    """Values V(t_k, z) at the output times, as returned by `solve`.

    Parameters
    ----------
    grid : Grid
        The grid the values live on.
    times : numpy.ndarray, shape (T,)
        Output times, s, strictly increasing.
    values : numpy.ndarray, shape (T, *grid.shape)
        V at each output time; the set at time ``times[k]`` is {values[k] <= 0}.
    settings : Settings
        The settings of the solve.
    stats : dict
        Solver statistics: "steps", "stages", "cells_updated" (counts), "wall", "t_derivatives",
        "t_hamiltonian", "t_other" (s of wall time) and "cpu_derivatives", "cpu_hamiltonian", "cpu_other" (s of
        CPU time of the process, all threads); with a band also "band_rebuilds", "t_band" and "cpu_band"; "empty_from"
        (s) when the set vanished.
    """

    grid: Grid
    times: np.ndarray
    values: np.ndarray
    settings: Settings
    stats: dict = field(default_factory=dict)

    def occupancy(self, dims=(0, 1), margin: float | None = None, level: float = 0.0) -> Occupancy:
        """The sets {V <= level} projected onto `dims` (min over the other axes) as a `reach.Occupancy`.

        Parameters
        ----------
        dims : tuple of int
            The two axes to project onto (default the first two, x and y in m).
        margin : float, optional
            Outward buffer of every set, in the units of the chosen axes (m). Default `default_margin`: one
            cell of the two axes in set mode, half a cell in tube mode, which keeps the occupancy a superset of
            the exact set in the analytic tests (the schemes shrink a front by a fraction of a cell; contour
            chords cut the rest). ``margin=0`` gives the raw zero level set.
        level : float
            The level whose sublevel set is taken (units of V).

        Returns
        -------
        Occupancy
            One polygon set per output time in `times`.
        """
        if margin is None:
            margin = default_margin(self.grid, dims, self.settings.mode)
        return Occupancy.from_values(self.grid, self.times, self.values, dims=dims, level=level, margin=margin)

    def at(self, t: float) -> np.ndarray:
        """Values at an output time.

        Parameters
        ----------
        t : float
            One of the output times `times`, s (matched to 1e-9 s).

        Returns
        -------
        numpy.ndarray
            V at t, of the grid's shape (a view into `values`).

        Raises
        ------
        ReachError
            When t is not an output time.
        """
        i = int(np.argmin(np.abs(self.times - t)))
        if abs(self.times[i] - t) > 1e-9:
            raise ReachError(f"{t} is not an output time; output times are {self.times}")
        return self.values[i]


def default_margin(grid: Grid, dims=(0, 1), mode: str = "set") -> float:
    """The outward buffer that `Solution.occupancy` applies by default.

    Parameters
    ----------
    grid : Grid
        The grid of the solve.
    dims : tuple of int
        The axes the occupancy is projected onto.
    mode : {"set", "tube"}
        The solve's `Settings.mode`.

    Returns
    -------
    float
        One grid cell (the largest spacing of the axes `dims`) for ``mode="set"``, half a cell for
        ``mode="tube"``, in the units of those axes (m).

    Raises
    ------
    SettingsError
        When `mode` is neither "set" nor "tube".

    Notes
    -----
    Measured on the growing disk (r0 = 0.1, to t = 2 s, WENO5 + RK3): the raw zero level set lags the exact
    front by at most 0.60 cells (set) / 0.34 cells (tube) at 101^2 and 0.21 / 0.14 cells at 201^2, so these
    margins contain the exact set on both grids and exceed it by at most one cell (see the guide page
    "The level-set solver", section "What the occupancy guarantees").
    Coarser grids, where the initial set spans less than a cell, can lag by more (1.4 / 0.6 cells at 51^2).
    """
    if mode not in ("set", "tube"):
        raise SettingsError(f"unknown mode {mode!r}; choose 'set' or 'tube'")
    return (1.0 if mode == "set" else 0.5) * float(max(grid.spacing[d] for d in dims))
