"""An exact symmetry cache of BA-FRS predictions for people whose heading density does not depend on position.

For `reach.RationalIrrationalHuman` with a fixed nominal heading u* (rational: WN(u*, sigma^2), irrational:
uniform), the joint dynamics of position and belief do not depend on the position, and turning u* by theta turns
every heading density by theta. The BA-FRS from position x with nominal heading u* is therefore the one from the
origin with nominal heading 0, rotated by u* and translated by x: only the belief changes the set.

`CachedBAFRSPredictor` solves the canonical problem (origin, heading 0) once per belief interval of a table over
P(rational) in [0, 1] and answers every prediction by a lookup and a rigid motion. The entry of the interval
[a, b] starts from the belief box [a - hw, b + hw] (clipped to [0, 1]; hw = `belief_halfwidth`), which contains
the box [p - hw, p + hw] of every belief p in [a, b]. A reachable set grows with its initial set, so the entry's
set contains the set a direct `reach.BAFRSPredictor` solve gives for any belief of the interval. The discrete
solver keeps that order only approximately: its WENO5 derivatives are not a monotone scheme, and the entry's zero
level set was measured up to 0.19 cells inside the direct one on some beliefs (0.16 cells at the recorded
benchmark's settings; the first-order monotone scheme keeps the order exactly). Each entry is therefore grown by
`containment_margin` (default half a cell) beyond the direct predictor's own margin.

Tables live on disk (`reach.cache_store`), one `.npz` file per entry (the polygons as WKB bytes, never pickled),
in a folder named by the SHA-256 of every parameter that changes the sets (`cache_key`), under
`default_cache_dir()`. Files are written to a temporary name and renamed (`os.replace`), so processes of a sweep
can share one folder; a file that cannot be read or does not match its key is rebuilt.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time as _time
from pathlib import Path

import numpy as np

from .bafrs import BELIEF_LAG_RATE, BAFRSPredictor, _check_position, _check_times
from .beliefs import MixingToward, validate_belief
from . import cache_entries as _entries
from .cache_entries import CacheTableEntries
from .cache_store import FORMAT_VERSION, default_cache_dir, library_version, source_digest
from .errors import ModelError
from .heading_view import HeadingView
from .occupancy import Occupancy
from .predictor import Predictor
from .rational_irrational_human import RationalIrrationalHuman
from .rigid_motion import rigid_motion

#: The in-memory tables of this process (`reach.cache_entries`), cleared by tests and benchmarks as
#: `reach.cache._MEMORY.clear()`.
_MEMORY = _entries._MEMORY
#: Relative prediction times are rounded to this many decimals (seconds) in the key (1e-9 s).
TIME_DECIMALS = 9


def is_symmetric(human) -> bool:
    """Whether a person model's BA-FRS is a rigid motion of one computed at the origin with heading 0.

    Parameters
    ----------
    human : HumanModel
        A person model.

    Returns
    -------
    bool
        True exactly for a `reach.RationalIrrationalHuman` with a fixed nominal heading (not a goal).
    """
    return type(human) is RationalIrrationalHuman and human.goal is None


def _check_table_size(belief_intervals) -> int:
    if isinstance(belief_intervals, (bool, np.bool_)) or not isinstance(belief_intervals, (int, np.integer)) \
            or belief_intervals < 1:
        raise ModelError(f"belief_intervals must be a positive integer, got {belief_intervals!r}")
    return int(belief_intervals)


class CachedBAFRSPredictor(CacheTableEntries, Predictor):
    """BA-FRS predictions of a rational / irrational person by table lookup and rigid motion:
    `predict(position, belief, times, heading=None) -> Occupancy`.

    Parameters
    ----------
    human : RationalIrrationalHuman
        A model with a fixed nominal heading (its `nominal_heading`, rad, is the default heading of `predict`).
    delta : float
        Density threshold δ >= 0, 1/rad, as for `reach.BAFRSPredictor`.
    gamma : float
        Observation rate, 1/s.
    cell : float
        Spacing of the window, m (there is no `grid`: the window follows the person).
    pad : float
        Extra half-width of the window, m.
    belief_cells : int
        Points of the belief axis; default 41 with the bound (`belief_estimate`), the defaults of
        `reach.BAFRSPredictor` before its two-hypothesis default of 61 points with "least": a table holds
        belief_cells - 1 entries, each a solve, and the tables of the shipped calibrations and scenarios keep
        the sets they were measured with.
    r0 : float
        Radius of the initial disk, m.
    belief_halfwidth : float
        Half-width of the initial belief box (probability).
    n_headings : int
        Headings sampled on [-π, π).
    intrinsic : MixingToward, optional
        None or a `reach.MixingToward`.
    settings : Settings, optional
        Solver settings, as for `reach.BAFRSPredictor`.
    belief_scale : float, optional
        m per unit of probability in the initial values.
    margin : float, optional
        Outward buffer of every set, m.
    belief_margin : float, optional
        Outward buffer for the belief resolution, m, as for `reach.BAFRSPredictor` (default: its allowance).
    belief_lag_rate : float, optional
        The convergence rate of the bound, as for `reach.BAFRSPredictor`.
    belief_estimate : {"least", "halved", "bound"}
        The default belief allowance, as for `reach.BAFRSPredictor` (default "bound").
    xy_margin : {"cell", "shared"}
        The xy margin of every entry, as for `reach.BAFRSPredictor` (default "cell": one xy cell; "shared": the
        larger of one cell and 0.3 cell + the belief allowance, see `reach.xy_margin`).
    belief_intervals : int, optional
        The number of equal intervals of P(rational) in [0, 1] in the table, >= 1; default belief_cells - 1,
        one per belief cell.
    containment_margin : float, optional
        Length, m (default half a cell), by which every entry is grown to cover the solver's departure from
        monotonicity (see the module docstring).
    clip_to_reach : bool
        Intersect every entry with the disk of radius r0 + speed (t - t0) (a polygon circumscribing it) where a
        person of that top speed can be at all: exact, so no true position is cut (the clip of
        `safeplan.simulate.clip_to_reach`, done once per entry instead of once per prediction).
    cache_dir : str or os.PathLike, optional
        The folder of the tables; default `default_cache_dir()`.
    persist : bool
        False keeps the tables in memory only.

    Raises
    ------
    ModelError
        For a model without the symmetry (use `reach.BAFRSPredictor` for those).

    Notes
    -----
    Guarantee: the set returned for belief p contains the set `reach.BAFRSPredictor` returns for p at the origin
    with heading 0: its entry starts from a larger belief box and is grown by `containment_margin`. At other
    positions and headings it is that set moved rigidly, as the true reachable set moves; a direct solve there
    differs by up to about a grid cell, because the grid is not rotation-invariant.
    """

    kind = "bafrs"

    def __init__(self, human, delta: float, gamma: float = 1.0, cell: float = 0.1, pad: float = 0.5,
                 belief_cells: int = 41, r0: float = 0.1, belief_halfwidth: float = 0.2, n_headings: int = 72,
                 intrinsic=None, settings=None, belief_scale: float | None = None, margin: float | None = None,
                 belief_intervals: int | None = None, containment_margin: float | None = None,
                 clip_to_reach: bool = False, cache_dir=None, persist: bool = True,
                 belief_margin: float | None = None, belief_lag_rate: float = BELIEF_LAG_RATE,
                 belief_estimate: str = "bound", xy_margin: str = "cell"):
        if not is_symmetric(human):
            raise ModelError(f"CachedBAFRSPredictor needs a RationalIrrationalHuman with a fixed nominal heading "
                             f"(its sets are then rigid motions of one set), got {human!r}; use "
                             f"reach.BAFRSPredictor for this model")
        if intrinsic is not None and type(intrinsic) is not MixingToward:
            raise ModelError(f"CachedBAFRSPredictor supports intrinsic=None or a reach.MixingToward, "
                             f"got {intrinsic!r}")
        self.human = human
        self.heading = float(human.nominal_heading)
        band = human.min_speed if human.min_speed < human.speed else None   # a speed band is kept
        canonical = RationalIrrationalHuman(sigma=human.sigma, speed=human.speed, nominal_heading=0.0,
                                            min_speed=band)
        common = dict(delta=delta, gamma=gamma, cell=cell, pad=pad, belief_cells=belief_cells, r0=r0,
                      n_headings=n_headings, intrinsic=intrinsic, settings=settings, belief_scale=belief_scale,
                      margin=margin, belief_margin=belief_margin, belief_lag_rate=belief_lag_rate,
                      belief_estimate=belief_estimate, xy_margin=xy_margin)
        #: the direct predictor of the canonical problem (origin, heading 0) with these settings
        self.direct = BAFRSPredictor(canonical, belief_halfwidth=belief_halfwidth, **common)
        n = _check_table_size(int(belief_cells) - 1 if belief_intervals is None else belief_intervals)
        self.belief_intervals = n
        cm = 0.5 * float(cell) if containment_margin is None else containment_margin
        if isinstance(cm, bool) or not isinstance(cm, (int, float, np.floating)) or not math.isfinite(cm) \
                or cm < 0:
            raise ModelError(f"containment_margin must be a non-negative length (m), got {containment_margin!r}")
        self.containment_margin = float(cm)
        self.clip_to_reach = bool(clip_to_reach)
        self.edges = np.linspace(0.0, 1.0, n + 1)
        # an entry's box [a - hw, b + hw] is the box of half-width hw + (b - a) / 2 around the interval's middle
        self._entry_solver = BAFRSPredictor(canonical, belief_halfwidth=belief_halfwidth + 0.5 / n, **common)
        self.cache_dir = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
        self.persist = bool(persist)
        self._params = self._describe()
        self._keys: dict = {}
        self.last_timing: dict = {}
        self.last_entry: tuple | None = None
        self._warned_io = False

    # -- the key ---------------------------------------------------------------------------------------------
    def _describe(self) -> dict:
        d = self.direct
        intr = None if d.intrinsic is None else {"reference": d.intrinsic.reference.tolist(),
                                                  "rate": d.intrinsic.mixing_rate}
        # a speed band's lowest speed (absent for one speed, so that those keys are unchanged)
        band = {"min_speed": d.human.min_speed} if d.human.min_speed < d.human.speed else {}
        return {"format": FORMAT_VERSION, "model": "RationalIrrationalHuman", "sigma": d.human.sigma, **band,
                "speed": d.human.speed, "delta": d.delta, "gamma": d.gamma, "cell": d.cell, "pad": d.pad,
                "belief_cells": d.belief_cells, "r0": d.r0, "belief_halfwidth": d.belief_halfwidth,
                "n_headings": d.n_headings, "intrinsic": intr, "settings": dataclasses.asdict(d.settings),
                "belief_scale": d.belief_scale, "margin": d.margin, "belief_margin": d.belief_margin,
                "belief_lag_rate": d.belief_lag_rate, "belief_estimate": d.belief_estimate,
                "xy_margin": d.xy_margin,
                "belief_intervals": self.belief_intervals,
                "containment_margin": self.containment_margin, "clip_to_reach": self.clip_to_reach,
                "library": library_version(), "source": source_digest()}

    @staticmethod
    def relative_times(times) -> np.ndarray:
        """The times a table is solved on and keyed by.

        Parameters
        ----------
        times : array_like, shape (T,)
            Absolute prediction times, s, strictly increasing.

        Returns
        -------
        numpy.ndarray, shape (T,)
            times - times[0], s, rounded to 1e-9 s.
        """
        t = _check_times(times)
        return np.round(t - t[0], TIME_DECIMALS)

    def cache_key(self, times) -> str:
        """The key of the table for these prediction times.

        Parameters
        ----------
        times : array_like, shape (T,)
            Prediction times, s (only times - times[0] matters).

        Returns
        -------
        str
            SHA-256 (hex) of every parameter that changes the sets, the prediction times relative to the first,
            the table size, the library version and the source of the modules that compute the sets.
        """
        rel = tuple(float(x) for x in self.relative_times(times))
        key = self._keys.get(rel)
        if key is None:
            text = json.dumps({**self._params, "times": [repr(x) for x in rel]}, sort_keys=True)
            key = hashlib.sha256(text.encode()).hexdigest()
            if len(self._keys) > 64:
                self._keys.clear()
            self._keys[rel] = key
        return key

    def table_dir(self, times) -> Path:
        """The folder holding the table for these prediction times.

        Parameters
        ----------
        times : array_like, shape (T,)
            Prediction times, s.

        Returns
        -------
        pathlib.Path
            cache_dir / "bafrs" / key, with one file per belief interval.
        """
        return self.cache_dir / "bafrs" / self.cache_key(times)

    def entry_index(self, p_rational: float) -> int:
        """The table interval holding a belief.

        Parameters
        ----------
        p_rational : float
            P(rational), in [0, 1].

        Returns
        -------
        int
            i such that edges[i] <= p_rational <= edges[i + 1], in [0, belief_intervals).
        """
        return int(min(max(int(math.floor(float(p_rational) * self.belief_intervals)), 0), self.belief_intervals - 1))

    # -- prediction ------------------------------------------------------------------------------------------
    def predict(self, position, belief, times, heading: float | None = None) -> Occupancy:
        """Where the person can be at each time, from the table.

        The table entry of the belief's interval (built on first use) is rotated by the heading about the
        origin and translated to the position.

        Parameters
        ----------
        position : array_like, shape (2,)
            Position (x, y) measured at times[0], m.
        belief : array_like, shape (2,)
            (P(rational), P(irrational)).
        times : array_like, shape (T,)
            Absolute times, s, strictly increasing, T >= 2.
        heading : float, optional
            Nominal heading, rad; default the model's.

        Returns
        -------
        Occupancy
            One (x, y) polygon set (m) per time, containing the set `reach.BAFRSPredictor` gives for this
            belief (see the Notes of the class).

        Raises
        ------
        ModelError
            When the position, belief, times or heading is malformed.
        """
        t_start = _time.perf_counter()
        x = _check_position(position)
        b = validate_belief(np.asarray(belief, dtype=float).reshape(-1), 2)
        t = _check_times(times)
        theta = self.heading if heading is None else float(heading)
        if not math.isfinite(theta):
            raise ModelError(f"heading must be a finite angle (rad), got {heading!r}")
        rel = np.round(t - t[0], TIME_DECIMALS)
        key = self.cache_key(t)
        i = self.entry_index(b[0])
        t1 = _time.perf_counter()
        geoms, source = self._entry(rel, key, i)
        t2 = _time.perf_counter()
        occ = Occupancy(t, rigid_motion(geoms, theta, x))
        self.last_entry = (i, float(self.edges[i]), float(self.edges[i + 1]))
        self.last_timing = {"lookup": t2 - t1, "source": source, "transform": _time.perf_counter() - t2,
                            "total": _time.perf_counter() - t_start}
        return occ

    def predict_many(self, positions, beliefs, times, headings=None) -> list:
        """Predictions for several people at shared times.

        Parameters
        ----------
        positions : array_like, shape (N, 2)
            Measured positions, m.
        beliefs : array_like, shape (N, 2)
            (P(rational), P(irrational)) per person.
        times : array_like, shape (T,)
            Shared absolute times, s.
        headings : array_like, shape (N,), optional
            Nominal headings, rad; default the model's for everyone.

        Returns
        -------
        list of Occupancy
            One per person, as from `predict`.
        """
        pos = np.asarray(positions, dtype=float).reshape(-1, 2)
        bel = np.asarray(beliefs, dtype=float).reshape(len(pos), 2)
        hs = [None] * len(pos) if headings is None else list(np.asarray(headings, dtype=float).reshape(len(pos)))
        return [self.predict(p, b, times, h) for p, b, h in zip(pos, bel, hs)]

    def with_heading(self, heading: float) -> "HeadingView":
        """This table seen as a predictor of a person with nominal heading `heading` (rad).

        Returns
        -------
        HeadingView
            A `reach.Predictor` whose `predict(position, belief, times)` is `self.predict(..., heading=heading)`;
            views share the table, so one cached predictor serves every person and every replan.
        """
        return HeadingView(self, heading)

    def __repr__(self):
        d = self.direct
        return (f"CachedBAFRSPredictor({self.human!r}, delta={d.delta}, gamma={d.gamma}, cell={d.cell}, "
                f"belief_intervals={self.belief_intervals})")


def bafrs_predictor(human, delta: float, cache: bool = True, **kwargs):
    """The BA-FRS predictor for a person model.

    Parameters
    ----------
    human : HumanModel
        The person model.
    delta : float
        Density threshold δ >= 0, 1/rad.
    cache : bool
        Use the symmetry cache when the model allows it.
    **kwargs
        Keyword arguments of the chosen class (the cache-only ones, belief_intervals, cache_dir and persist,
        are dropped for a direct predictor; a `grid` selects the direct predictor).

    Returns
    -------
    CachedBAFRSPredictor or BAFRSPredictor
        A `CachedBAFRSPredictor` when `cache`, no `grid` is given and the model has the symmetry
        (`is_symmetric`); else a `reach.BAFRSPredictor`, which solves directly (its kernels compile once per
        process, and new positions, beliefs or parameters never recompile them).
    """
    if cache and is_symmetric(human) and kwargs.get("grid") is None:
        kwargs.pop("grid", None)
        return CachedBAFRSPredictor(human, delta, **kwargs)
    for k in ("belief_intervals", "cache_dir", "persist"):
        kwargs.pop(k, None)
    return BAFRSPredictor(human, delta, **kwargs)
