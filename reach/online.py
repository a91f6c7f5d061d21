"""The online predictor: one object per person that takes in observations and predicts where the person can be.

    online = reach.OnlinePredictor(model, prior, predictor, gamma=1.0, horizon=3.2, step=0.4)
    online.observe(t, (x, y))        # increasing times, any rate; or arrays of times (N,) and positions (N, 2)
    occ = online.predict()           # reach.Occupancy from the last observation's time, every `step` s

Each observation (t, x) after the first gives the heading of the displacement from the previous one (atan2;
none for a displacement under `min_step` m) and updates the belief with `reach.BeliefTracker` over the
displacement's duration. With `observed_heading=True` the model's nominal heading follows the observed heading
(the rational / irrational model of a person whose goal is unknown): the heading of a displacement is judged
against the heading observed before it, and the model used to predict is the one around the last heading.
`predict` calls the predictor at the last observed position with the current belief, then (optionally) cuts
every set to the disk where a person of speed `clip_speed` can be at all, and grows the set of every look-ahead
by its calibrated margin (`margins`, from `reach.calibrate`). This is the interface a closed loop, a ROS node or
any hardware loop calls.
"""
from __future__ import annotations

import math

import numpy as np

from .belief_tracker import BeliefTracker
from .errors import ReachError
from .human_model import HumanModel
from .rational_irrational_human import RationalIrrationalHuman
from .circumscribed import grown
from .occupancy import Occupancy
from .reach_disk import clip_to_reach

#: Relative tolerance on look-aheads that fall on the calibration's step grid.
_GRID_TOL = 1e-6


class ObservationError(ReachError):
    """An observation out of time order, a malformed position, or a prediction asked of a person not observed."""


def observed_heading(p_prev, p_next, min_step: float = 0.01) -> float | None:
    """The heading (rad) of the displacement p_prev -> p_next (m), or None when it is shorter than `min_step` m."""
    d = np.asarray(p_next, dtype=float) - np.asarray(p_prev, dtype=float)
    if float(np.hypot(d[0], d[1])) < min_step:
        return None
    return math.atan2(d[1], d[0])


def with_nominal_heading(model: HumanModel, heading: float) -> HumanModel:
    """The model around the nominal heading `heading` (rad): for `RationalIrrationalHuman` a copy with that fixed
    nominal heading; any other model must provide `with_nominal_heading(heading)`."""
    if hasattr(model, "with_nominal_heading"):
        return model.with_nominal_heading(heading)
    if isinstance(model, RationalIrrationalHuman):
        if model.goal is not None:
            raise ReachError(f"{model!r} heads to a goal; an observed nominal heading needs a model without one")
        band = model.min_speed if model.min_speed < model.speed else None
        return RationalIrrationalHuman(sigma=model.sigma, speed=model.speed, nominal_heading=float(heading),
                                       min_speed=band)
    raise ReachError(f"{type(model).__name__} has no nominal heading to follow the observations "
                     f"(observed_heading=True needs a RationalIrrationalHuman or a with_nominal_heading method)")


def prediction_times(t0: float, horizon: float, step: float) -> np.ndarray:
    """t0, t0 + step, ..., t0 + horizon (s): round(horizon / step) equal steps (at least one)."""
    n = max(1, int(round(horizon / step)))
    return t0 + np.linspace(0.0, horizon, n + 1)


class OnlinePredictor:
    """One person's belief, observed heading and predictor, fed with observations (see the module docstring).

    Call `observe(t, position)` with each measurement and `predict(horizon)` for the occupancy from the last one.

    Parameters
    ----------
    model : reach.HumanModel
        The person model (K hypotheses). With `observed_heading` its nominal heading is replaced by the observed
        one (before any heading is observed, the model as given is used).
    prior : array_like of float, shape (K,)
        The belief before any observation.
    predictor : reach.Predictor or callable
        A predictor (`predict(position, belief, times) -> Occupancy`), or a factory `f(model) -> Predictor`
        called with the current model (again whenever `observed_heading` changes the model).
    gamma : float, optional
        Observation rate of the belief (1/s), default 1.
    horizon : float, optional
        Seconds predicted ahead (default 3.2), positive.
    step : float, optional
        Seconds between the predicted sets (default 0.4), positive and at most `horizon`.
    observed_heading : bool, optional
        Whether the model's nominal heading follows the last observed heading (default False).
    r0 : float, optional
        Radius (m) of the initial disk of the reach clip (`clip_speed`), default 0.1, positive.
    clip_speed : float or None, optional
        If given (m/s), every set is intersected with the disk of radius r0 + clip_speed (t - t0) around the
        measured position: where a person of that top speed can be at all.
    margins : array_like of float, shape (M,), or None, optional
        Metres added around the set at look-ahead k step, k = 0..M-1 (the conformal margins of a
        `reach.Calibration`; a negative margin erodes the set); a prediction may then look at most (M - 1) step
        ahead, and (M - 1) step must reach `horizon`.
    intrinsic : reach.IntrinsicChange or None, optional
        An intrinsic change of λ for the belief tracker.
    min_step : float, optional
        Displacements shorter than this (m) carry no heading (default 0.01).
    speed_band : reach.RelativeSpeedBand or None, optional
        If given, the model's speeds follow the person: before each prediction the model gets the speed band
        [v_lo, v_hi] = `speed_band.band(v_obs)` of the speed v_obs observed over the band's window (the model
        needs a `with_speeds(min_speed, speed)` method, and `predictor` must be a factory).
    margins_per_speed : bool, optional
        With a speed band: the margins are seconds, multiplied by the person's top speed v_hi (m/s) before they
        grow the sets (speed-scaled conformal scores, `reach.calibrate` option speed_scaled). Default False.

    Raises
    ------
    ReachError
        Naming the value, for a model that is not a `reach.HumanModel`, a non-positive horizon, step or r0, a
        step longer than the horizon, a non-positive clip_speed, a predictor that is neither a predictor nor
        callable, or margins that are fewer than two, NaN, infinite or too short for the horizon, a speed band
        with a model that has no `with_speeds` or a predictor that is not a factory (and for a prior or gamma
        the belief tracker rejects).
    """

    def __init__(self, model: HumanModel, prior, predictor, *, gamma: float = 1.0, horizon: float = 3.2,
                 step: float = 0.4, observed_heading: bool = False, r0: float = 0.1, clip_speed: float | None = None,
                 margins=None, intrinsic=None, min_step: float = 0.01, speed_band=None,
                 margins_per_speed: bool = False):
        if not isinstance(model, HumanModel):
            raise ReachError(f"model must be a reach.HumanModel, got {model!r}")
        for name, v in (("horizon", horizon), ("step", step), ("r0", r0)):
            if not (np.ndim(v) == 0 and np.isfinite(v) and v > 0):
                raise ReachError(f"{name} must be a positive number, got {v!r}")
        if step > horizon * (1 + 1e-9):
            raise ReachError(f"step {step} s is longer than the horizon {horizon} s")
        if clip_speed is not None and not (np.isfinite(clip_speed) and clip_speed > 0):
            raise ReachError(f"clip_speed must be None or a positive speed (m/s), got {clip_speed!r}")
        self.base_model = model
        self.tracker = BeliefTracker(model, prior, gamma=gamma, intrinsic=intrinsic)
        self.prior = self.tracker.belief
        if hasattr(predictor, "predict"):
            self._factory, self._predictor = None, predictor
        elif callable(predictor):
            self._factory, self._predictor = predictor, None
        else:
            raise ReachError(f"predictor must be a reach.Predictor or a factory f(model) -> Predictor, "
                             f"got {predictor!r}")
        self.horizon, self.step = float(horizon), float(step)
        self.observed_heading = bool(observed_heading)
        self.r0 = float(r0)
        self.clip_speed = None if clip_speed is None else float(clip_speed)
        self.min_step = float(min_step)
        self.margins = None
        if margins is not None:
            m = np.asarray(margins, dtype=float).reshape(-1)
            if len(m) < 2 or np.any(np.isnan(m)):
                raise ReachError(f"margins must be at least two distances (m), got {margins!r}")
            if np.any(np.isinf(m)):
                bad = [k for k in range(len(m)) if np.isinf(m[k])]
                raise ReachError(f"margins at look-aheads {[round(k * self.step, 6) for k in bad]} s are infinite: "
                                 f"too few calibration samples for the requested coverage")
            if (len(m) - 1) * self.step < self.horizon * (1 - 1e-9):
                raise ReachError(f"{len(m)} margins every {self.step} s do not reach the horizon {self.horizon} s")
            self.margins = m
        if speed_band is not None:
            if not hasattr(speed_band, "band") or not hasattr(model, "with_speeds"):
                raise ReachError(f"a speed band needs a band(v_obs) object and a model with with_speeds(min_speed, "
                                 f"speed), got {speed_band!r} and {type(model).__name__}")
            if self._factory is None:
                raise ReachError("a speed band needs a predictor factory f(model) -> Predictor (the model's speeds "
                                 "change with the observations)")
        if margins_per_speed and speed_band is None:
            raise ReachError("margins_per_speed needs a speed band (the margins are multiplied by its top speed)")
        self.speed_band = speed_band
        self.margins_per_speed = bool(margins_per_speed)
        self.last_timing = {}
        self.reset()

    # -- state ----------------------------------------------------------------------------------------------
    def reset(self, prior=None) -> None:
        """Forget every observation; the belief returns to `prior` (default: the constructor's prior)."""
        self.tracker.model = self.base_model
        self.tracker.reset(self.prior if prior is None else prior)
        self.time: float | None = None
        self.position: np.ndarray | None = None
        self.heading: float | None = None
        self.velocity: np.ndarray | None = None
        self._recent: list = []

    @property
    def belief(self) -> np.ndarray:
        """The current belief (K,)."""
        return self.tracker.belief

    @property
    def model(self) -> HumanModel:
        """The model the next prediction uses (around the last observed heading if `observed_heading`)."""
        return self.tracker.model

    @property
    def observed_speed(self) -> float | None:
        """The speed (m/s) over the speed band's window of the observations since the person was last unseen
        (default window without a band); None before two observations."""
        from .speed_band import DEFAULT_WINDOW, observed_speed
        if len(self._recent) < 2:
            return None
        t, p = zip(*self._recent)
        return observed_speed(t, p, getattr(self.speed_band, "window", DEFAULT_WINDOW))

    @property
    def speeds(self) -> tuple | None:
        """(v_lo, v_hi), m/s, of the speed band for the next prediction; None without a speed band."""
        return None if self.speed_band is None else tuple(self.speed_band.band(self.observed_speed))

    @property
    def predictor(self):
        """The predictor the next prediction uses (built from the factory for the current model, and for the
        observed speed band if any)."""
        if self._factory is not None:
            key = (self.tracker.model, self.speeds)
            built = getattr(self, "_built_for", None)
            if self._predictor is None or built is None or built[0] is not key[0] or built[1] != key[1]:
                model = self.tracker.model if key[1] is None else self.tracker.model.with_speeds(*key[1])
                self._predictor = self._factory(model)
                self._built_for = key
        return self._predictor

    @property
    def kind(self) -> str:
        return getattr(self.predictor, "kind", type(self.predictor).__name__)

    # -- observations -----------------------------------------------------------------------------------------
    def observe(self, t, position) -> np.ndarray:
        """Take in the person at `position` at time `t`, or a batch of observations.

        `position` None (or a row of NaN in a batch) means the person was not seen at t: the next observation
        then starts a new displacement (the belief is kept). Each displacement of at least `min_step` updates the
        belief with its heading over its duration.

        Parameters
        ----------
        t : float or array_like of float, shape (N,)
            Observation time(s) (s), finite, strictly increasing (also across calls).
        position : array_like of float, shape (2,) or (N, 2), or None
            Measured position(s) (m); None for a single unseen observation.

        Returns
        -------
        numpy.ndarray of float, shape (K,)
            The belief after the observations.

        Raises
        ------
        ObservationError
            For a time that is not finite or not after the previous one, a position that is not two finite
            coordinates, or a batch whose positions do not have shape (N, 2).
        """
        if np.ndim(t) == 0:
            self._observe_one(float(t), position)
            return self.belief
        times = np.asarray(t, dtype=float).reshape(-1)
        pos = np.asarray(position, dtype=float)
        if pos.shape != (len(times), 2):
            raise ObservationError(f"a batch of {len(times)} times needs positions of shape ({len(times)}, 2), "
                                   f"got {pos.shape}")
        for ti, pi in zip(times, pos):
            self._observe_one(float(ti), None if np.any(np.isnan(pi)) else pi)
        return self.belief

    def _observe_one(self, t: float, position) -> None:
        if not math.isfinite(t):
            raise ObservationError(f"observation time must be finite, got {t!r}")
        if self.time is not None and t <= self.time:
            raise ObservationError(f"observation times must increase: {t!r} s after {self.time!r} s")
        if position is None:
            self.time, self.position, self.velocity = t, None, None
            self._recent = []
            return
        p = np.asarray(position, dtype=float).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ObservationError(f"position must be two finite coordinates (m), got {position!r}")
        if self.position is not None:
            dt = t - self.time
            self.velocity = (p - self.position) / dt
            h = observed_heading(self.position, p, self.min_step)
            if h is not None:
                if self.observed_heading:
                    # "rational" means: keeps (about) the heading it had; the first heading seen has no reference
                    if self.heading is not None:
                        self.tracker.model = with_nominal_heading(self.base_model, self.heading)
                        self.tracker.observe(self.position, h, dt)
                    self.tracker.model = with_nominal_heading(self.base_model, h)
                else:
                    self.tracker.observe(self.position, h, dt)
                self.heading = h
        self.time, self.position = t, p
        self._recent.append((t, p))
        keep = getattr(self.speed_band, "window", 0.8) + 1e-6
        while len(self._recent) > 2 and self._recent[1][0] <= t - keep:
            self._recent.pop(0)

    # -- prediction -------------------------------------------------------------------------------------------
    def times(self, horizon: float | None = None) -> np.ndarray:
        """The prediction times from the last observation: every `step` s up to min(horizon, self.horizon)."""
        if self.time is None:
            raise ObservationError("no observation yet: observe(t, position) before predicting")
        h = self.horizon if horizon is None else min(float(horizon), self.horizon)
        return prediction_times(self.time, h, self.step)

    def predict(self, horizon: float | None = None) -> Occupancy:
        """Where the person can be from the last observation's time, every `step` up to the horizon.

        Parameters
        ----------
        horizon : float or None, optional
            Look at most this far ahead (s; default and maximum: the constructor's horizon).

        Returns
        -------
        reach.Occupancy
            occ.times[0] is the last observation's time; set k is the predictor's set, cut to the reach disk
            (if `clip_speed`) and grown by margins[k] (if calibrated).

        Raises
        ------
        ObservationError
            When nothing has been observed yet, or the person was not seen at the last observation.
        """
        if self.time is None:
            raise ObservationError("no observation yet: observe(t, position) before predicting")
        if self.position is None:
            raise ObservationError("the person was not seen at the last observation: nothing to predict from")
        times = self.times(horizon)
        pred = self.predictor
        if getattr(pred, "uses_velocity", False):
            v = np.zeros(2) if self.velocity is None else self.velocity
            occ = pred.predict(self.position, self.belief, times, velocity=v)
        else:
            occ = pred.predict(self.position, self.belief, times)
        self.last_timing = {k: float(v) for k, v in getattr(pred, "last_timing", {}).items()
                            if isinstance(v, (int, float))}
        if self.clip_speed is not None:
            occ = clip_to_reach(occ, self.position, self.r0, self.clip_speed)
        if self.margins is not None:
            scale = self.speeds[1] if self.margins_per_speed else 1.0
            occ = grow_by_margins(occ, self.margins * scale, self.step)
        return occ

    def __repr__(self):
        where = "not observed" if self.time is None else f"last seen at t = {self.time:g} s"
        return f"OnlinePredictor({self.kind}, {where}, belief={np.round(self.belief, 4).tolist()})"


def margin_at(margins: np.ndarray, step: float, lookahead: float) -> float:
    """The margin (m) at `lookahead` s: margins[k] on the grid k step, the larger neighbour between grid points."""
    x = lookahead / step
    k = int(round(x))
    if abs(x - k) <= _GRID_TOL * max(1.0, x):
        lo = hi = k
    else:
        lo, hi = int(math.floor(x)), int(math.ceil(x))
    if hi >= len(margins):
        raise ReachError(f"look-ahead {lookahead:g} s is beyond the calibrated {(len(margins) - 1) * step:g} s")
    return float(max(margins[lo], margins[hi]))


def grow_by_margins(occ: Occupancy, margins, step: float) -> Occupancy:
    """Every set grown by the margin of its look-ahead (a polygon that contains the exact grown set), or eroded
    by a negative margin (by slightly less than |margin|, so that the polygon still contains the exact erosion)."""
    m = np.asarray(margins, dtype=float)
    t0 = float(occ.times[0])
    sets = []
    for t, g in zip(occ.times, occ.sets):
        q = margin_at(m, step, float(t) - t0)
        if g.is_empty or q == 0:
            sets.append(g)
        elif q > 0:
            sets.append(grown(g, q, quad_segs=16))
        else:
            sets.append(g.buffer(q * math.cos(math.pi / 64), quad_segs=16))
    return occ.replace_sets(sets)
