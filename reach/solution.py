"""The result of a solve: `Solution` (values at the output times, settings, statistics) and the outward margin
`default_margin` that its occupancy applies by default."""
from __future__ import annotations

import numpy as np

from .errors import ReachError, SettingsError
from .grid import Grid
from .occupancy import Occupancy
from .settings import Settings


class Solution:
    """Values V(t_k, z) at the output times, as returned by `solve`.

    A solution keeps either the full values or, from ``solve(..., outputs="projection")``, only their projection
    onto two axes (`projection`); `outputs` says which. The occupancy on those axes, the edge check and
    `projection` read the projection; `values` and `at` of a projection-only solution solve again once (the same
    solver on the same inputs: the same numbers) and keep the full values from then on.

    Parameters
    ----------
    grid : Grid
        The grid the values live on.
    times : numpy.ndarray, shape (T,)
        Output times, s, strictly increasing.
    values : numpy.ndarray, shape (T, *grid.shape), optional
        V at each output time; the set at time ``times[k]`` is {values[k] <= 0}. None for a projection-only
        solution.
    settings : Settings, optional
        The settings of the solve; default ``Settings()``.
    stats : dict, optional
        Solver statistics: "steps", "stages", "cells_updated" (counts), "wall", "t_derivatives",
        "t_hamiltonian", "t_other" (s of wall time) and "cpu_derivatives", "cpu_hamiltonian", "cpu_other" (s of
        CPU time of the process, all threads); with a band also "band_rebuilds", "t_band" and "cpu_band"; "empty_from"
        (s) when the set vanished.
    projection : numpy.ndarray, shape (T, grid.shape[a], grid.shape[b]), optional
        Without `values`: the minimum of V over the axes other than a < b, the axes `project_onto`.
    project_onto : tuple of int
        The two axes of `projection` (default (0, 1)).
    recompute : callable, optional
        Without `values`: returns the full values (shape (T, *grid.shape)) when they are first asked for.

    Raises
    ------
    ReachError
        When neither `values` nor `projection` is given, or a projection's shape does not match the grid and times.
    """

    def __init__(self, grid: Grid, times, values: np.ndarray | None = None, settings: Settings | None = None,
                 stats: dict | None = None, *, projection: np.ndarray | None = None, project_onto=(0, 1),
                 recompute=None):
        self.grid, self.times = grid, np.asarray(times, dtype=float).reshape(-1)
        self.settings = settings if settings is not None else Settings()
        self.stats = {} if stats is None else stats
        self.project_onto = tuple(sorted(int(d) for d in project_onto))
        if values is None and projection is None:
            raise ReachError("a Solution needs its values or their projection")
        self._values, self._projection, self._recompute = values, projection, recompute
        if values is None:
            a, b = self.project_onto
            want = (len(self.times), grid.shape[a], grid.shape[b])
            if np.shape(projection) != want:
                raise ReachError(f"a projection onto axes {self.project_onto} of {len(self.times)} times on a grid "
                                 f"of shape {grid.shape} has shape {want}, got {np.shape(projection)}")

    @property
    def outputs(self) -> str:
        """What the solve kept: "full" (the values on the whole grid) or "projection" (only `projection`; `values`
        solves again on first use)."""
        return "projection" if self._values is None else "full"

    @property
    def values(self) -> np.ndarray:
        """V at each output time, shape (T, *grid.shape); the set at time ``times[k]`` is {values[k] <= 0}.

        A projection-only solution solves again on the first access (the same numbers as a full solve) and keeps
        the result.

        Raises
        ------
        ReachError
            When the solution holds only a projection and no way to solve again.
        """
        if self._values is None:
            if self._recompute is None:
                raise ReachError(f"this solution kept only its projection onto axes {self.project_onto}; solve "
                                 f"with outputs='full' (reach.solve's default) to get the values on the whole grid")
            values = np.asarray(self._recompute())
            self._values, self._recompute = values, None
        return self._values

    def projection(self, dims=(0, 1)) -> np.ndarray:
        """The minimum of V over the axes other than `dims`, at each output time.

        Parameters
        ----------
        dims : tuple of int
            Two distinct axes of the grid (default x and y, (0, 1)), in any order.

        Returns
        -------
        numpy.ndarray, shape (T, grid.shape[a], grid.shape[b])
            With a < b the two axes: the axes in the grid's order, whatever the order of `dims`. The kept
            projection itself (do not modify it) when the solve kept these axes; the sets {projection <= 0}
            are the sets' projections onto these axes. `reach.Occupancy.from_values` and
            `reach.Occupancy.first_edge_time` take it in place of the values.

        Raises
        ------
        SettingsError
            When `dims` are not two distinct axes of the grid.
        """
        from .occupancy_from_grid import min_over_axes
        from .solver_outputs import check_projection_axes

        axes = check_projection_axes(self.grid, dims)
        if self._projection is not None and axes == self.project_onto:
            return self._projection
        others = tuple(d + 1 for d in range(self.grid.ndim) if d not in axes)
        return min_over_axes(self.values, others) if others else self.values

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
        return Occupancy.from_values(self.grid, self.times, self.projection(dims), dims=dims, level=level,
                                     margin=margin)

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

    def __repr__(self):
        return (f"Solution(grid={self.grid!r}, times={len(self.times)} from {self.times[0]:g} to "
                f"{self.times[-1]:g} s, outputs={self.outputs!r})")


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
