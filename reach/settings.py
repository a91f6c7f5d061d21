"""The numerical settings of the level-set solver: `Settings` (immutable, validated on creation).

Besides the scheme, integrator, CFL number and mode, the settings say which cells a step updates: the active
box (the bounding box of the set widened by `box_margin` cells) and, inside it, the narrow band of
`band` cells, one half-width for every axis or one per axis, and what the band's stencils read beyond its ends
(`band_edges`, likewise one treatment for every axis or one per axis).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SettingsError
from .schemes import GHOST, SCHEMES

_INTEGRATORS = {"rk1": 1, "rk2": 2, "rk3": 3, "euler": 1}
# TVD Runge-Kutta (Shu-Osher) as stages V <- a u0 + (1 - a) (V + dt L(V)), L evaluated at t + c dt
_STAGES = {"rk1": ((0.0, 0.0),), "euler": ((0.0, 0.0),),
           "rk2": ((0.0, 0.0), (0.5, 1.0)),
           "rk3": ((0.0, 0.0), (0.75, 1.0), (1.0 / 3.0, 0.5))}


@dataclass(frozen=True)
class Settings:
    """Numerical settings of `solve` (immutable).

    Parameters
    ----------
    scheme : {"weno5", "eno2", "first"}
        Upwind approximation of the spatial derivatives (order 5, 2 or 1).
    integrator : {"rk3", "rk2", "rk1"}
        TVD Runge-Kutta time integrator of that order ("euler" is an alias of "rk1").
    cfl : float
        CFL number in (0, 1]: each step is cfl / max(sum_i alpha_i / dx_i) seconds, alpha_i the dissipation
        bounds (units of axis i per s).
    mode : {"set", "tube"}
        "set": the set at exactly t; "tube": the set reached by time t (V only decreases).
    direction : {"forward", "backward"}
        "forward": reachable from the initial set; "backward": can reach the target set.
    dissipation : {"local", "global"}
        Lax-Friedrichs bounds per cell from the system, or their maximum over the grid.
    active_box : bool
        Update only a box around {V <= 0} widened by `box_margin` cells, joined with the box around
        {V <= `reach.solver.BOX_LEVEL_CELLS` cells} (a part of the set thinner than a cell, which can grow back).
        The front moves less than a cell per step, so it never leaves the box.
    box_margin : int
        Widening of the active box, in cells, at least 2 GHOST = 6. The frozen values outside the box still
        leak in through the stencils: with 12 cells the growing disk's front moved by 0.02 cells at 201^2;
        with the default 20 the results equal the full grid's to 0.001 cells at 101^2 to 401^2.
    band : int, tuple of int or None
        None (update the whole active box), a half-width w in cells, at least GHOST + 1 = 4, or one such
        half-width per axis of the grid: update only the cells within w_i cells along every axis i (a box
        of half-widths w_i in index space) of a cell where V changes sign, inside the active box (the
        narrow-band method). The box margin used with a band is at least max(w_i) + 2 cells. Needs
        ``active_box=True``.
    band_rebuild : int, "front" or None
        Steps between two rebuilds of the band, >= 1; None: automatic, see `band_rebuild_steps`; "front": a
        rebuild whenever the front may have moved, since the last one, by w_i - GHOST - 1 cells along some
        axis i (its speed along i bounded by the largest dissipation bound of that axis, alpha_i / dx_i cells
        per s), so that an axis along which the front moves slowly does not force rebuilds.
    band_edges : {"extrapolate", "freeze"} or tuple of them
        What the stencils at the band's ends read beyond it, for every axis or one entry per axis:
        "extrapolate" refreshes the cells beyond the band's ends along that axis at every stage by
        sign-preserving linear extrapolation (`reach.narrowband.extrapolate_band_edges`, suited to values that
        grow like a distance away from the front); "freeze" leaves their last values. Neither changes a sign
        outside the band.
    step_rate : {"box", "band"}
        Where the CFL step's largest rate max sum_i alpha_i / dx_i (1/s) is taken: over the active box at
        every step ("box"), or over the cells the band updates, at each rebuild of the band ("band"; without
        a band, the box). The cells outside the band are not updated, so they do not limit the step; with
        ``band_rebuild="front"`` the front's speed along each axis is then also the largest over the band's
        cells, and between rebuilds the active box is not recomputed (only whether the band still holds a
        cell with V <= 0).

    Raises
    ------
    SettingsError
        When a value is not one of those allowed (the message names it).
    """

    scheme: str = "weno5"
    integrator: str = "rk3"
    cfl: float = 0.75
    mode: str = "set"
    direction: str = "forward"
    dissipation: str = "local"
    active_box: bool = True
    box_margin: int = 20
    band: int | tuple | None = None
    band_rebuild: int | str | None = None
    band_edges: str | tuple = "extrapolate"
    step_rate: str = "box"

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise SettingsError(f"unknown scheme {self.scheme!r}; choose one of {sorted(SCHEMES)}")
        if self.integrator not in _INTEGRATORS:
            raise SettingsError(f"unknown integrator {self.integrator!r}; choose one of rk1, rk2, rk3")
        if not (isinstance(self.cfl, (int, float)) and np.isfinite(self.cfl) and 0 < self.cfl <= 1):
            raise SettingsError(f"cfl must be in (0, 1], got {self.cfl}")
        if self.mode not in ("set", "tube"):
            raise SettingsError(f"unknown mode {self.mode!r}; choose 'set' or 'tube'")
        if self.direction not in ("forward", "backward"):
            raise SettingsError(f"unknown direction {self.direction!r}; choose 'forward' or 'backward'")
        if self.dissipation not in ("local", "global"):
            raise SettingsError(f"unknown dissipation {self.dissipation!r}; choose 'local' or 'global'")
        if int(self.box_margin) < 2 * GHOST:
            raise SettingsError(f"box_margin must be at least {2 * GHOST} cells, got {self.box_margin}")
        if isinstance(self.band, list):
            object.__setattr__(self, "band", tuple(self.band))
        if isinstance(self.band_edges, list):
            object.__setattr__(self, "band_edges", tuple(self.band_edges))
        widths = self.band if isinstance(self.band, tuple) else (self.band,)
        if self.band is not None and not (len(widths) > 0 and all(
                isinstance(w, (int, np.integer)) and not isinstance(w, bool) and w >= GHOST + 1 for w in widths)):
            raise SettingsError(f"band must be None, a whole number of cells >= {GHOST + 1} or a tuple of them "
                                f"(one per axis), got {self.band!r}")
        if self.band_rebuild is not None and self.band_rebuild != "front" and not (
                isinstance(self.band_rebuild, (int, np.integer)) and not isinstance(self.band_rebuild, bool)
                and self.band_rebuild >= 1):
            raise SettingsError(f"band_rebuild must be None, 'front' or a whole number of steps >= 1, got "
                                f"{self.band_rebuild!r}")
        edges = self.band_edges if isinstance(self.band_edges, tuple) else (self.band_edges,)
        if len(edges) == 0 or any(e not in ("extrapolate", "freeze") for e in edges):
            raise SettingsError(f"unknown band_edges {self.band_edges!r}; choose 'extrapolate' or 'freeze' (or a "
                                f"tuple of them, one per axis)")
        if self.step_rate not in ("box", "band"):
            raise SettingsError(f"unknown step_rate {self.step_rate!r}; choose 'box' or 'band'")
        if self.band is not None and not self.active_box:
            raise SettingsError("band needs active_box=True (the band is searched inside the active box)")

    def band_rebuild_steps(self) -> int:
        """Steps between two rebuilds of the narrow band.

        Returns
        -------
        int
            `band_rebuild` when it is a number; otherwise the largest number of steps over which the front (at most
            `cfl` cells per step along any axis) stays GHOST + 1 cells inside the band along its narrowest
            axis: max(1, floor((min_i w_i - GHOST - 1) / cfl)). 0 when there is no band.
        """
        if self.band is None:
            return 0
        if isinstance(self.band_rebuild, (int, np.integer)):
            return int(self.band_rebuild)
        return max(1, int((min(self._widths()) - GHOST - 1) / self.cfl))

    def _widths(self) -> tuple:
        return self.band if isinstance(self.band, tuple) else (self.band,)

    def band_widths(self, ndim: int) -> np.ndarray:
        """The band's half-width along each axis of an `ndim`-D grid.

        Parameters
        ----------
        ndim : int
            The grid's number of axes.

        Returns
        -------
        numpy.ndarray of int64, shape (ndim,)
            Cells; `band` repeated when it is one number.

        Raises
        ------
        SettingsError
            When there is no band, or `band` is a tuple whose length is not `ndim`.
        """
        if self.band is None:
            raise SettingsError("these settings have no band (band=None)")
        return np.array(self._per_axis("band", self._widths(), ndim), dtype=np.int64)

    def band_extrapolated_axes(self, ndim: int) -> np.ndarray:
        """Which axes of an `ndim`-D grid have extrapolated band edges (`band_edges`).

        Parameters
        ----------
        ndim : int
            The grid's number of axes.

        Returns
        -------
        numpy.ndarray of bool, shape (ndim,)
            True where the band's edges along that axis are "extrapolate", False where "freeze".

        Raises
        ------
        SettingsError
            When `band_edges` is a tuple whose length is not `ndim`.
        """
        edges = self.band_edges if isinstance(self.band_edges, tuple) else (self.band_edges,)
        return np.array([e == "extrapolate" for e in self._per_axis("band_edges", edges, ndim)], dtype=np.bool_)

    def _per_axis(self, name, values, ndim):
        if len(values) == 1 and not isinstance(getattr(self, name), tuple):
            return values * ndim
        if len(values) != ndim:
            raise SettingsError(f"{name} = {getattr(self, name)!r} has {len(values)} entries for a {ndim}-D grid; "
                                f"give one value or one per axis")
        return values
