"""The record of a calibration: `reach.Calibration` (fitted model, options, conformal margins), its TOML file.

    cal.save("cal.toml"); cal = reach.Calibration.load("cal.toml"); online = cal.online()

A calibration made with coverage "every_group" (`reach.group_conformal`) also records its groups, their sample
counts and their own quantiles per look-ahead; files written before those keys existed load as "pooled".
The TOML writing and the checks of the group keys are `reach.calibration_file`.
"""
from __future__ import annotations

import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .calibration_file import _group_keys, _is_number, _to_toml, _toml_value
from .calibration_kinds import PREDICTORS, RELATIVE_SPEED, check_kind
from .conformal import (
    CalibrationError,
    make_samples,
    min_samples,
    score_samples,
    subsample,
    wilson_interval,
)
from .group_conformal import COVERAGES
from .online import OnlinePredictor
from .rational_irrational_human import RationalIrrationalHuman
from .speed_band import RelativeSpeedBand, SpeedBandError


@dataclass(frozen=True)
class Calibration:
    """A calibrated predictor: the fitted model, the predictor's options and the conformal margins per look-ahead.

    Made by `calibrate`, written and read with `save` / `load`; `online()` gives the calibrated
    `reach.OnlinePredictor` of one person.

    Parameters
    ----------
    predictor : str
        The predictor kind ("bafrs", "frs", "bayes", "cv" or a registered kind).
    alpha : float
        Miscoverage in (0, 1): the calibrated sets hold the true position with probability >= 1 - alpha per
        look-ahead.
    horizon : float
        Seconds predicted ahead.
    step : float
        Seconds between look-aheads.
    history : float
        Seconds observed before each prediction.
    speed : float
        The fitted model's speed (m/s).
    sigma : float
        The fitted model's heading spread (rad).
    prior : tuple of float
        (P(rational), P(irrational)) of the fitted model, summing to one.
    gamma : float
        Belief observation rate (1/s).
    r0 : float
        Initial disk radius (m).
    clip : bool
        Whether the sets are cut to the reach disk of `speed`.
    margins : tuple of float
        The conformal margins (m; s with the option speed_scaled, see `speed_scaled`) at look-aheads k step,
        k = 0..K, K = horizon / step; inf where the samples are too few.
    n_calibration : int
        The number of samples behind the margins.
    shrink : bool, optional
        Whether margins may be negative (signed scores); default False.
    options : dict, optional
        The predictor's keyword arguments.
    n_fit_tracks : int, optional
        Tracks the model was fitted on.
    n_calibration_tracks : int, optional
        Tracks the margins were calibrated on.
    data : str, optional
        A description of the tracks.
    speed_band : tuple of float, optional
        For a kind whose speeds follow the observed speed (`RELATIVE_SPEED`): the fitted
        `reach.RelativeSpeedBand` as its six numbers (`to_list`); empty otherwise.
    coverage : {"pooled", "every_group"}, optional
        How the margins were chosen: the conformal quantile of all calibration samples ("pooled", default), or
        the largest of the calibration groups' own quantiles ("every_group", `reach.group_conformal`).
    groups : tuple of str, optional
        With "every_group": the calibration groups (a pooled group of small ones named by its members joined by
        "+"); empty otherwise.
    group_samples : tuple of int, optional
        Calibration samples per group, in the order of `groups`.
    group_margins : tuple of tuple of float, optional
        Each group's own conformal quantile per look-ahead (same units as `margins`), in the order of `groups`.
    """

    predictor: str
    alpha: float
    horizon: float
    step: float
    history: float
    speed: float
    sigma: float
    prior: tuple
    gamma: float
    r0: float
    clip: bool
    margins: tuple
    n_calibration: int
    shrink: bool = False
    options: dict = field(default_factory=dict)
    n_fit_tracks: int = 0
    n_calibration_tracks: int = 0
    data: str = ""
    speed_band: tuple = ()
    coverage: str = "pooled"
    groups: tuple = ()
    group_samples: tuple = ()
    group_margins: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "speed_band", tuple(float(x) for x in self.speed_band))
        object.__setattr__(self, "groups", tuple(str(g) for g in self.groups))
        object.__setattr__(self, "group_samples", tuple(int(n) for n in self.group_samples))
        object.__setattr__(self, "group_margins", tuple(tuple(float(x) for x in row) for row in self.group_margins))
        if self.coverage not in COVERAGES:
            raise CalibrationError(f"coverage = {self.coverage!r} is not one of {COVERAGES}")
        if not (len(self.groups) == len(self.group_samples) == len(self.group_margins)):
            raise CalibrationError(f"groups ({len(self.groups)}), group_samples ({len(self.group_samples)}) and "
                                   f"group_margins ({len(self.group_margins)}) must have one entry per group")
        for g, row in zip(self.groups, self.group_margins):
            if len(row) != len(self.margins):
                raise CalibrationError(f"group_margins of group {g!r} has {len(row)} entries, margins "
                                       f"{len(self.margins)}")

    @property
    def deciding_groups(self) -> tuple:
        """With coverage "every_group": the group whose quantile is the margin, per look-ahead (the first of
        ties); empty otherwise."""
        if not self.groups:
            return ()
        q = np.asarray(self.group_margins, dtype=float)
        return tuple(self.groups[int(j)] for j in np.argmax(q, axis=0))

    def group_table(self) -> dict:
        """{group: {"n": samples, "margins": its own quantiles per look-ahead}} (empty for "pooled")."""
        return {g: {"n": n, "margins": list(q)} for g, n, q in zip(self.groups, self.group_samples,
                                                                      self.group_margins)}

    @property
    def lookaheads(self) -> np.ndarray:
        """The calibrated look-aheads k step (s), k = 0..K."""
        return self.step * np.arange(len(self.margins))

    @property
    def speed_scaled(self) -> bool:
        """Whether the margins are seconds, multiplied by each person's top speed (option speed_scaled of a
        kind with a speed band: scores divided by the person's v_hi, so that fast and slow scenes share one
        scale)."""
        return bool(self.speed_band) and bool(self.options.get("speed_scaled", False))

    @property
    def ok(self) -> bool:
        """Whether every margin is finite (enough calibration samples for 1 - alpha)."""
        return bool(np.all(np.isfinite(self.margins)))

    def model(self) -> RationalIrrationalHuman:
        """The fitted person model (nominal heading 0 until a heading is observed)."""
        return RationalIrrationalHuman(sigma=self.sigma, speed=self.speed, nominal_heading=0.0)

    def factory(self):
        """f(model) -> Predictor with this calibration's options."""
        check_kind(self.predictor)
        builder, defaults = PREDICTORS[self.predictor]
        opts = {**defaults, **self.options, "gamma": self.gamma, "r0": self.r0}
        return lambda model: builder(model, opts)

    def online(self, calibrated: bool = True) -> OnlinePredictor:
        """A fresh `reach.OnlinePredictor` of one person with this calibration.

        Parameters
        ----------
        calibrated : bool, optional
            Grow the sets by the conformal margins (default True); False gives the uncalibrated predictor.

        Returns
        -------
        reach.OnlinePredictor
            With the fitted model around the observed heading, the prior, gamma, horizon, step, r0, the reach clip
            (if `clip`) and the margins (if `calibrated`).

        Raises
        ------
        CalibrationError
            When `calibrated` and a margin is infinite (too few calibration samples for 1 - alpha, or more than
            alpha of them had an empty predicted set at that look-ahead).
        """
        if calibrated and not self.ok:
            bad = self.lookaheads[~np.isfinite(self.margins)]
            why = (f"{self.n_calibration} calibration samples are fewer than the {min_samples(self.alpha)} that "
                   f"coverage 1 - {self.alpha} needs" if self.n_calibration < min_samples(self.alpha) else
                   f"more than alpha = {self.alpha} of the {self.n_calibration} calibration samples had an empty "
                   f"predicted set there")
            raise CalibrationError(f"the margins at look-aheads {bad.tolist()} s are infinite: {why}")
        band = RelativeSpeedBand.from_list(self.speed_band) if self.speed_band else None
        # with a band the predictor cuts its sets to the reach disk of the person's own top speed
        return OnlinePredictor(self.model(), self.prior, self.factory(), gamma=self.gamma, horizon=self.horizon,
                               step=self.step, observed_heading=True, r0=self.r0,
                               clip_speed=self.speed if self.clip and band is None else None,
                               margins=np.asarray(self.margins) if calibrated else None, speed_band=band,
                               margins_per_speed=self.speed_scaled)

    def evaluate(self, tracks, max_samples: int | None = None, seed: int = 0, stride: float | None = None,
                 progress: bool = False) -> dict:
        """Coverage and area of the calibrated sets on (held-out) tracks, per look-ahead.

        Parameters
        ----------
        tracks : sequence
            (times (N,) s, positions (N, 2) m) pairs or objects with `.times` and `.positions`.
        max_samples : int or None, optional
            At most this many samples, chosen at random (default None: all).
        seed : int, optional
            Seed of the random choice (default 0).
        stride : float or None, optional
            The least time (s) between two samples of one track (default history + horizon: no overlap).
        progress : bool, optional
            Show a progress bar (default False).

        Returns
        -------
        dict
            Lists over the look-aheads: lookahead (s), n, covered, coverage, wilson_lo, wilson_hi (the 95 % Wilson
            interval of the coverage), area_mean and area_median (m^2).

        Raises
        ------
        CalibrationError
            When no sample in the tracks is long enough for the history and the horizon, or a margin is infinite.
        """
        samples = subsample(make_samples(tracks, self.history, self.horizon, self.step, stride), max_samples, seed)
        if not samples:
            raise CalibrationError("no sample in the tracks is long enough for the history and the horizon")
        scores, areas = score_samples(self.online, samples, progress)  # calibrated sets: absolute distances
        covered = (scores <= 1e-9).sum(axis=0)
        n = np.full(scores.shape[1], len(samples))
        lo, hi = wilson_interval(covered, n)
        return {"lookahead": self.lookaheads.tolist(), "n": n.tolist(), "covered": covered.tolist(),
                "coverage": (covered / n).tolist(), "wilson_lo": lo.tolist(), "wilson_hi": hi.tolist(),
                "area_mean": areas.mean(axis=0).tolist(), "area_median": np.median(areas, axis=0).tolist()}

    # -- files --------------------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        d = asdict(self)
        d["prior"] = list(self.prior)
        d["margins"] = list(self.margins)
        if self.speed_band:
            d["speed_band"] = list(self.speed_band)
        else:
            del d["speed_band"]       # files of kinds without a band stay as they were
        if self.coverage == "pooled" and not self.groups:
            for key in ("coverage", "groups", "group_samples", "group_margins"):
                del d[key]            # pooled files stay as they were
        else:
            d["groups"] = list(self.groups)
            d["group_samples"] = list(self.group_samples)
            d["group_margins"] = [list(row) for row in self.group_margins]
        return d

    def save(self, path, overwrite: bool = False) -> Path:
        """Write the calibration as TOML to `path`.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.
        overwrite : bool, optional
            Replace an existing file (default False: refuse).

        Returns
        -------
        pathlib.Path
            The path written.

        Raises
        ------
        CalibrationError
            When `path` exists and `overwrite` is False.
        """
        path = Path(path)
        if path.exists() and not overwrite:
            raise CalibrationError(f"{path} exists; pass overwrite=True (CLI: --force) to replace it")
        path.write_text(_to_toml(self.to_dict()))
        return path

    @classmethod
    def load(cls, path) -> Calibration:
        """Read a file written by `save`.

        Parameters
        ----------
        path : str or os.PathLike
            The TOML calibration file.

        Returns
        -------
        Calibration
            The calibration.

        Raises
        ------
        CalibrationError
            Naming the file and key, for a file that cannot be read or parsed, a missing, unknown or malformed key,
            or inconsistent values (prior, alpha, the number of margins).
        """
        path = Path(path)
        try:
            raw = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise CalibrationError(f"{path}: cannot read the calibration ({exc})") from None
        return cls.from_dict(raw, str(path))

    @classmethod
    def from_dict(cls, raw: dict, source: str = "<dict>") -> Calibration:
        kinds = {"predictor": str, "alpha": float, "horizon": float, "step": float, "history": float,
                 "speed": float, "sigma": float, "gamma": float, "r0": float, "clip": bool, "n_calibration": int,
                 "shrink": bool}
        vals = {}
        for key, typ in kinds.items():
            if key not in raw:
                raise CalibrationError(f"{source}: missing key {key!r}")
            v = raw[key]
            if typ is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if not isinstance(v, typ) or (typ is int and isinstance(v, bool)):
                raise CalibrationError(f"{source}: {key} = {v!r} must be a {typ.__name__}")
            vals[key] = v
        for key in ("prior", "margins"):
            v = raw.get(key)
            if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                raise CalibrationError(f"{source}: {key} must be a list of numbers, got {v!r}")
            vals[key] = tuple(float(x) for x in v)
        if vals["predictor"] not in PREDICTORS:
            raise CalibrationError(f"{source}: predictor = {vals['predictor']!r} is not one of {sorted(PREDICTORS)}")
        if len(vals["prior"]) != 2 or abs(sum(vals["prior"]) - 1) > 1e-6 or min(vals["prior"]) < 0:
            raise CalibrationError(f"{source}: prior = {list(vals['prior'])} must be two probabilities summing to one")
        if not 0 < vals["alpha"] < 1:
            raise CalibrationError(f"{source}: alpha = {vals['alpha']} must lie in (0, 1)")
        if len(vals["margins"]) != round(vals["horizon"] / vals["step"]) + 1:
            raise CalibrationError(f"{source}: margins has {len(vals['margins'])} entries, horizon / step + 1 = "
                                   f"{round(vals['horizon'] / vals['step']) + 1} expected")
        opts = raw.get("options", {})
        if not isinstance(opts, dict):
            raise CalibrationError(f"{source}: options must be a table, got {opts!r}")
        extra = set(raw) - set(kinds) - {"prior", "margins", "options", "n_fit_tracks", "n_calibration_tracks",
                                         "data", "speed_band", "coverage", "groups", "group_samples",
                                         "group_margins"}
        if extra:
            raise CalibrationError(f"{source}: unknown keys {sorted(extra)}")
        band = raw.get("speed_band", [])
        if not isinstance(band, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                 for x in band):
            raise CalibrationError(f"{source}: speed_band must be a list of numbers, got {band!r}")
        if band:
            try:
                RelativeSpeedBand.from_list(band)
            except SpeedBandError as exc:
                raise CalibrationError(f"{source}: speed_band: {exc}") from None
        if (vals["predictor"] in RELATIVE_SPEED) != bool(band):
            raise CalibrationError(f"{source}: predictor {vals['predictor']!r} "
                                   + ("needs a speed_band (six numbers)" if not band else "takes no speed_band"))
        groups = _group_keys(raw, source, len(vals["margins"]))
        return cls(**vals, options=dict(opts), n_fit_tracks=int(raw.get("n_fit_tracks", 0)),
                   n_calibration_tracks=int(raw.get("n_calibration_tracks", 0)), data=str(raw.get("data", "")),
                   speed_band=tuple(float(x) for x in band), **groups)


# moved to reach.calibration_file, importable from here as before
_MOVED = (_is_number, _toml_value)
