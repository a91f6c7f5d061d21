"""Calibration of a predictor from recorded tracks, with a coverage guarantee per look-ahead.

    cal = reach.calibrate(tracks, predictor="bafrs", alpha=0.05, horizon=3.2, step=0.4, history=3.2)
    cal.save("cal.toml"); cal = reach.Calibration.load("cal.toml"); online = cal.online()

The training tracks are split by track into a fitting part and a calibration part (`fit_fraction`).
On the fitting part the person model is fitted: the rational / irrational model around the last observed heading
(`reach.RationalIrrationalHuman` with an observed nominal heading), its speed the `speed_quantile` of the step
speeds, its heading spread sigma and its prior P(rational) by maximum likelihood (EM) of the mixture
w WN(0, sigma^2) + (1 - w) / (2 pi) over the deviations of the future displacement headings from the last
observed one. On the calibration part each sample is predicted with that model (`reach.OnlinePredictor`,
clipped to the reach disk of the fitted speed) and the final margin per look-ahead is chosen by split conformal
prediction (`reach.conformal`): coverage >= 1 - alpha at every look-ahead on exchangeable data.
The same is done for every predictor kind, so that they are compared at equal coverage: "bafrs", "frs" (the
margin then acts as a speed quantile per look-ahead), "bayes" (the smallest set of `mass`, then the margin) and
"cv" (the constant-velocity disk, whose radius is the margin). "bafrs:band" is the BA-FRS whose speed is a band
that follows each person's observed speed (`reach.speed_band`: [a v_obs, b v_obs + c], the coefficients fitted
on the fitting part; the sets are then cut to the reach disk of the person's own top speed), and "frs:band" the
full FRS disk of that top speed.
`register_predictor` adds a kind.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .bafrs import BAFRSPredictor
from .bayes import BayesPredictor
from .conformal import (CalibrationError, as_tracks, conformal_quantile, make_samples, min_samples, score_samples,
                        split_tracks, subsample, wilson_interval)
from .cv import ConstantVelocityPredictor
from .frs import FullFRSPredictor
from .angles import wrap_angle
from .rational_irrational_human import RationalIrrationalHuman
from .wrapped_normal import wrapped_normal_pdf
from .online import OnlinePredictor, observed_heading
from .solver import Settings
from .speed_band import RelativeSpeedBand, SpeedBandError, fit_relative_speed_band

#: kind -> (builder(model, options) -> Predictor, default options)
PREDICTORS = {
    "bafrs": (lambda m, o: BAFRSPredictor(m, delta=o["delta"], gamma=o["gamma"], r0=o["r0"], cell=o["cell"],
                                          belief_cells=o["belief_cells"], settings=_bafrs_settings(o["mode"])),
              dict(delta=0.1, cell=0.4, belief_cells=11, mode="set")),
    "frs": (lambda m, o: FullFRSPredictor(m.speed, r0=o["r0"], cell=o["cell"]), dict(cell=0.4)),
    "bayes": (lambda m, o: BayesPredictor(m, mass=o["mass"], cell=o["cell"], initial_radius=o["r0"]),
              dict(mass=0.9, cell=0.1)),
    "cv": (lambda m, o: ConstantVelocityPredictor(radius=o["r0"]), dict()),
}
# the BA-FRS whose speed band follows the person's observed speed (`reach.speed_band`)
PREDICTORS["bafrs:band"] = (PREDICTORS["bafrs"][0], {"delta": 0.1, "cell": 0.4, "belief_cells": 11, "mode": "set",
                                                     "band_quantiles": [0.05, 0.95], "band_window": 0.8,
                                                     "speed_scaled": False})
# the full FRS disk of each person's own top speed (the band's v_hi)
PREDICTORS["frs:band"] = (PREDICTORS["frs"][0], {"cell": 0.4, "band_quantiles": [0.05, 0.95], "band_window": 0.8,
                                                 "speed_scaled": False})
#: kinds whose model speeds follow the observed speed: calibrate fits a `reach.RelativeSpeedBand` for them
RELATIVE_SPEED = {"bafrs:band", "frs:band"}
#: kinds whose sets are not cut to the reach disk of the model speed by default (the extrapolated disk of a
#: fast walker may lie outside it and the cut set would be empty)
NO_CLIP = {"cv"}


def _bafrs_settings(mode: str) -> Settings:
    """The BA-FRS solver settings: mode "set" (where the person is at exactly t, walking at the model speed) or
    "tube" (where the person can be by time t: any speed up to the model speed, stops included)."""
    if mode not in ("set", "tube"):
        raise CalibrationError(f"bafrs option mode must be 'set' or 'tube', got {mode!r}")
    return Settings(scheme="weno5", integrator="rk2", mode=mode, dissipation="local", box_margin=8)


def register_predictor(kind: str, builder, defaults: dict | None = None, relative_speed: bool = False) -> None:
    """Make `kind` calibratable: builder(model, options) -> Predictor, options = gamma, r0 and `defaults`
    (a cached BA-FRS, say, registers itself here). With `relative_speed` the model's speeds follow each person's
    observed speed (a fitted `reach.RelativeSpeedBand`; the model passed to the builder then carries the band,
    and `defaults` may hold band_quantiles (low, high) and band_window (s))."""
    PREDICTORS[str(kind)] = (builder, dict(defaults or {}))
    if relative_speed:
        RELATIVE_SPEED.add(str(kind))
    else:
        RELATIVE_SPEED.discard(str(kind))


def _check_kind(kind: str) -> None:
    if kind not in PREDICTORS:
        raise CalibrationError(f"predictor {kind!r} is not one of {sorted(PREDICTORS)}")


# -- fitting ----------------------------------------------------------------------------------------------------

def step_speeds(tracks) -> np.ndarray:
    """Speeds (m/s) of every displacement between consecutive samples of the tracks."""
    v = [np.hypot(*np.diff(p, axis=0).T) / np.diff(t) for t, p in as_tracks(tracks) if len(t) > 1]
    return np.concatenate(v) if v else np.zeros(0)


def heading_deviations(samples, min_step: float = 0.01) -> np.ndarray:
    """Deviations (rad, in [-pi, pi)) of the headings of the future displacements (between look-aheads) from the
    last observed heading, over all samples with an observed heading."""
    out = []
    for s in samples:
        seen = [observed_heading(a, b, min_step) for a, b in zip(s.obs_positions[:-1], s.obs_positions[1:])]
        seen = [h for h in seen if h is not None]
        h0 = seen[-1] if seen else None
        if h0 is None:
            continue
        for a, b in zip(s.truth[:-1], s.truth[1:]):
            h = observed_heading(a, b, min_step)
            if h is not None:
                out.append(h - h0)
    return wrap_angle(np.asarray(out, dtype=float))


def fit_heading_mixture(deviations, sigma0: float = 0.3, w0: float = 0.8, iterations: int = 200):
    """Maximum-likelihood (EM) fit of w WN(0, sigma^2) + (1 - w) / (2 pi) to heading deviations (rad).

    Returns (sigma, w): the spread (rad, clipped to [0.02, 1.5]) and the weight of the rational component."""
    d = np.asarray(deviations, dtype=float)
    if len(d) < 10:
        raise CalibrationError(f"{len(d)} heading deviations are too few to fit the heading model (need 10)")
    sigma, w = float(sigma0), float(w0)
    for _ in range(iterations):
        a = w * wrapped_normal_pdf(d, sigma)
        r = a / (a + (1 - w) / (2 * math.pi))
        w_new = float(np.clip(r.mean(), 1e-3, 1 - 1e-3))
        sigma_new = float(np.clip(math.sqrt(np.sum(r * d * d) / max(np.sum(r), 1e-12)), 0.02, 1.5))
        done = abs(w_new - w) < 1e-7 and abs(sigma_new - sigma) < 1e-7
        sigma, w = sigma_new, w_new
        if done:
            break
    return sigma, w


# -- the calibration ----------------------------------------------------------------------------------------------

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

    def __post_init__(self):
        object.__setattr__(self, "speed_band", tuple(float(x) for x in self.speed_band))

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
        _check_kind(self.predictor)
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
    def load(cls, path) -> "Calibration":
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
    def from_dict(cls, raw: dict, source: str = "<dict>") -> "Calibration":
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
        if len(vals["margins"]) != int(round(vals["horizon"] / vals["step"])) + 1:
            raise CalibrationError(f"{source}: margins has {len(vals['margins'])} entries, horizon / step + 1 = "
                                   f"{int(round(vals['horizon'] / vals['step'])) + 1} expected")
        opts = raw.get("options", {})
        if not isinstance(opts, dict):
            raise CalibrationError(f"{source}: options must be a table, got {opts!r}")
        extra = set(raw) - set(kinds) - {"prior", "margins", "options", "n_fit_tracks", "n_calibration_tracks",
                                         "data", "speed_band"}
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
        return cls(**vals, options=dict(opts), n_fit_tracks=int(raw.get("n_fit_tracks", 0)),
                   n_calibration_tracks=int(raw.get("n_calibration_tracks", 0)), data=str(raw.get("data", "")),
                   speed_band=tuple(float(x) for x in band))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else ("nan" if math.isnan(v) else repr(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise CalibrationError(f"cannot write {v!r} to a calibration file")


def _to_toml(d: dict) -> str:
    lines = ["# safeplan / reach calibration (reach.Calibration.load reads it)"]
    tables = {k: v for k, v in d.items() if isinstance(v, dict)}
    lines += [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for name, t in tables.items():
        lines += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in t.items()]
    return "\n".join(lines) + "\n"


def calibrate(tracks, predictor: str = "bafrs", alpha: float = 0.05, horizon: float = 3.2, step: float = 0.4,
              history: float = 3.2, *, fit_fraction: float = 0.5, max_samples: int | None = 200,
              per_track: int | None = None, stride: float | None = None, speed_quantile: float = 0.9,
              gamma: float = 1.0, r0: float = 0.3, clip: bool | None = None, shrink: bool = False,
              options: dict | None = None, seed: int = 0,
              data: str = "", progress: bool = False) -> Calibration:
    """Fit a person model on part of `tracks` and calibrate `predictor` on the rest (see the module docstring).

    Parameters
    ----------
    tracks : sequence
        (times (N,) s, positions (N, 2) m) pairs or objects with `.times` and `.positions`; at least two.
    predictor : str, optional
        "bafrs" (default), "bafrs:band" (speeds relative to the observed speed), "frs", "bayes", "cv" or a kind
        added with `register_predictor`.
    alpha : float, optional
        Miscoverage in (0, 1), default 0.05: the calibrated sets hold the true position with probability
        >= 1 - alpha per look-ahead.
    horizon : float, optional
        Seconds predicted ahead (default 3.2).
    step : float, optional
        Seconds between look-aheads (default 0.4).
    history : float, optional
        Seconds observed before each prediction (default 3.2).
    fit_fraction : float, optional
        Share of the tracks (by track) used to fit the model; the rest calibrates the margins (default 0.5).
    max_samples : int or None, optional
        At most this many calibration samples, chosen at random (default 200; None: all).
    per_track : int or None, optional
        At most this many calibration samples per track (default None: no limit).
    stride : float or None, optional
        The least time (s) between two samples of one track (default history + horizon: no overlap).
    speed_quantile : float, optional
        The model speed is this quantile, in (0, 1], of the fitting tracks' step speeds (default 0.9; at least
        0.1 m/s).
    gamma : float, optional
        Belief observation rate (1/s), default 1.
    r0 : float, optional
        Initial disk radius (m), default 0.3.
    clip : bool or None, optional
        Whether to cut to the reach disk of the model speed (default None: yes but for "cv").
    shrink : bool, optional
        Signed scores (minus the distance to the boundary inside the set): a margin may then be negative and
        erode a set that is larger than 1 - alpha needs (for "frs": a smaller speed per look-ahead). The margin
        at look-ahead 0 is never negative. Default False.
    options : dict or None, optional
        The predictor's own options (default `PREDICTORS[kind][1]`).
    seed : int, optional
        Seed of the fit / calibration split and of the sample choice (default 0).
    data : str, optional
        A description of the tracks, stored in the calibration.
    progress : bool, optional
        Show a progress bar over the calibration samples (default False).

    Returns
    -------
    Calibration
        `ok` is False (and `online()` refuses) when the calibration samples are too few for 1 - alpha.

    Raises
    ------
    CalibrationError
        For an unknown kind, alpha outside (0, 1), speed_quantile outside (0, 1], fewer than two tracks, fitting
        tracks without a displacement, or options the predictor does not have.
    """
    _check_kind(predictor)
    if not (np.ndim(alpha) == 0 and 0 < alpha < 1):
        raise CalibrationError(f"alpha must lie in (0, 1), got {alpha!r}")
    if not 0 < speed_quantile <= 1:
        raise CalibrationError(f"speed_quantile must lie in (0, 1], got {speed_quantile!r}")
    tracks = as_tracks(tracks)
    if len(tracks) < 2:
        raise CalibrationError(f"calibration needs at least two tracks (one to fit, one to calibrate), "
                               f"got {len(tracks)}")
    fit_idx, cal_idx = split_tracks(len(tracks), fit_fraction, seed)
    fit_tracks = [tracks[i] for i in fit_idx]
    speeds = step_speeds(fit_tracks)
    if len(speeds) == 0:
        raise CalibrationError("the fitting tracks have no displacement to fit a speed to")
    speed = max(0.1, float(np.quantile(speeds, speed_quantile)))
    fit_samples = make_samples(fit_tracks, history, horizon, step, stride)
    sigma, w = fit_heading_mixture(heading_deviations(fit_samples))
    unknown = set(options or {}) - set(PREDICTORS[predictor][1])
    if unknown:
        raise CalibrationError(f"options {sorted(unknown)} are not options of {predictor!r} "
                               f"({sorted(PREDICTORS[predictor][1])})")
    opts = {**PREDICTORS[predictor][1], **(options or {})}
    band = ()
    if predictor in RELATIVE_SPEED:
        q = opts.get("band_quantiles", (0.05, 0.95))
        try:
            band = tuple(fit_relative_speed_band(fit_samples, step, float(q[0]), float(q[1]),
                                                 window=float(opts.get("band_window", 0.8)),
                                                 fallback=speed).to_list())
        except (SpeedBandError, TypeError, IndexError, ValueError) as exc:
            raise CalibrationError(f"{predictor}: cannot fit the speed band (band_quantiles = {q!r}): {exc}") \
                from None
    base = Calibration(predictor=predictor, alpha=float(alpha), horizon=float(horizon), step=float(step),
                       history=float(history), speed=speed, sigma=sigma, prior=(w, 1.0 - w), gamma=float(gamma),
                       r0=float(r0), clip=(predictor not in NO_CLIP) if clip is None else bool(clip),
                       margins=(0.0,) * (int(round(horizon / step)) + 1), n_calibration=0, shrink=bool(shrink),
                       options=opts, n_fit_tracks=len(fit_idx), n_calibration_tracks=len(cal_idx), data=str(data),
                       speed_band=band)
    cal_tracks = [tracks[i] for i in cal_idx]
    samples = subsample(make_samples(cal_tracks, history, horizon, step, stride), max_samples, seed, per_track)
    if samples:
        scores, _ = score_samples(lambda: base.online(calibrated=False), samples, progress, signed=shrink,
                                  per_speed=base.speed_scaled)
        margins = conformal_quantile(scores, alpha)
        margins[0] = max(margins[0], 0.0)
    else:
        margins = np.full(len(base.margins), math.inf)
    d = base.to_dict()
    d.update(margins=tuple(float(m) for m in margins), n_calibration=len(samples))
    d["prior"] = tuple(d["prior"])
    return Calibration(**d)
