"""The predictor kinds that `reach.calibrate` can calibrate: kind -> builder of the predictor and its options.

"bafrs", "frs" (the margin then acts as a speed quantile per look-ahead), "bayes" (the smallest set of `mass`,
then the margin) and "cv" (the constant-velocity disk, whose radius is the margin). "bafrs:band" is the BA-FRS
whose speed is a band that follows each person's observed speed (`reach.speed_band`), and "frs:band" the full FRS
disk of that band's top speed. `register_predictor` adds a kind.
"""
from __future__ import annotations

from .bafrs import BAFRSPredictor
from .bayes import BayesPredictor
from .conformal import CalibrationError
from .cv import ConstantVelocityPredictor
from .frs import FullFRSPredictor
from .solver import Settings

#: kind -> (builder(model, options) -> Predictor, default options)
#: The BA-FRS kinds leave out the belief allowance (`belief_margin` 0, `reach.belief_resolution`): a calibrated
#: set's coverage comes from the conformal margins, computed on the scores of the sets as solved, so they take up
#: the numerical lag of the coarse belief grid (11 cells) together with the model's error; the allowance, a bound
#: for the worst model (about 0.7 v t on 11 belief cells), would only add area. Files written before the option
#: existed load with 0 too. They keep the xy margin they were fitted with (`xy_margin`, `reach.xy_margin`): "cell"
#: for files that do not record it, whatever the predictor's default. Likewise the belief grid: `belief_cells` is
#: always recorded (the kind's default 11 for a file without it, not the predictor's), and `belief_estimate`
#: (what allowance a calibration with a `belief_margin` of None would add) is "bound" for files without it.
PREDICTORS = {
    "bafrs": (lambda m, o: BAFRSPredictor(m, delta=o["delta"], gamma=o["gamma"], r0=o["r0"], cell=o["cell"],
                                          belief_cells=o["belief_cells"], settings=_bafrs_settings(o["mode"]),
                                          belief_margin=o.get("belief_margin", 0.0),
                                          xy_margin=o.get("xy_margin", "cell"),
                                          belief_estimate=o.get("belief_estimate", "bound")),
              {"delta": 0.1, "cell": 0.4, "belief_cells": 11, "mode": "set", "belief_margin": 0.0,
               "xy_margin": "cell", "belief_estimate": "bound"}),
    "frs": (lambda m, o: FullFRSPredictor(m.speed, r0=o["r0"], cell=o["cell"]), {"cell": 0.4}),
    # window_pad: the automatic window's extra half-width (m) beyond the reach disk; the set is the same in any
    # window that holds it, and with the predictor's own least pad (0.25 m) a 0.9 set of a recorded person
    # came within two cells of the edge (TruncatedPredictionError) at the last look-ahead
    "bayes": (lambda m, o: BayesPredictor(m, mass=o["mass"], cell=o["cell"], initial_radius=o["r0"],
                                          margin=o.get("window_pad", 1.0)),
              {"mass": 0.9, "cell": 0.1, "window_pad": 1.0}),
    "cv": (lambda m, o: ConstantVelocityPredictor(radius=o["r0"]), {}),
}
# the BA-FRS whose speed band follows the person's observed speed (`reach.speed_band`)
PREDICTORS["bafrs:band"] = (PREDICTORS["bafrs"][0], {"delta": 0.1, "cell": 0.4, "belief_cells": 11, "mode": "set",
                                                     "belief_margin": 0.0, "xy_margin": "cell",
                                                     "belief_estimate": "bound", "band_quantiles": [0.05, 0.95],
                                                     "band_window": 0.8, "speed_scaled": False})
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


def check_kind(kind: str) -> None:
    """Raise `CalibrationError` naming `kind` unless it is a registered predictor kind."""
    if kind not in PREDICTORS:
        raise CalibrationError(f"predictor {kind!r} is not one of {sorted(PREDICTORS)}")

