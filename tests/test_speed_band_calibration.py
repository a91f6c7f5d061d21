"""Speeds relative to the observed speed: the band's fit against known generating laws, its calibration file,
the online predictor that follows each person's speed, and a scenario driven by a band calibration."""
import math

import numpy as np
import pytest
import shapely

import reach
from reach.conformal import CalibrationError, make_samples
from reach.speed_band import SpeedBandError, observed_speed

DT = 0.4


def changing_speed_walkers(n_tracks, rng, n_points=17, ratio=(0.6, 1.2), turn=0.05):
    """Tracks observed for 8 steps at a speed of their own (U(0.4, 1.6) m/s), then walking on at that speed
    times a ratio drawn from U(ratio), with a small heading random walk."""
    tracks = []
    for _ in range(n_tracks):
        v = rng.uniform(0.4, 1.6)
        speeds = np.full(n_points - 1, v)
        speeds[8:] *= rng.uniform(*ratio)
        h = rng.uniform(-math.pi, math.pi) + np.cumsum(rng.normal(0.0, turn, n_points - 1))
        steps = (speeds * DT)[:, None] * np.column_stack([np.cos(h), np.sin(h)])
        pos = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]) + rng.uniform(-5, 5, 2)
        tracks.append((DT * np.arange(n_points), pos))
    return tracks


def test_observed_speed_of_a_straight_walk():
    t = DT * np.arange(6)
    p = np.column_stack([1.3 * t, 0.0 * t])
    assert observed_speed(t, p, 0.8) == pytest.approx(1.3)
    assert observed_speed(t[:1], p[:1]) is None
    # the window reaches back 0.8 s: a stop before it does not count
    p2 = p.copy()
    p2[:3] = p2[3]
    assert observed_speed(t, p2, 0.8) == pytest.approx(1.3)
    assert observed_speed(t, p2, 2.0) == pytest.approx(1.3 * 0.8 / 2.0)


def test_fitted_band_recovers_the_generating_ratios():
    # future speed = r v_obs with r ~ U(0.6, 1.2): the 5 % quantile of r is 0.63, the 95 % line is 1.17 v_obs
    # (its pinball-loss minimum; the heading wiggle shortens straight-line speeds by under 1 %)
    tracks = changing_speed_walkers(600, np.random.default_rng(4))
    samples = make_samples(tracks, 3.2, 3.2, DT)
    band = reach.fit_relative_speed_band(samples, DT, 0.05, 0.95, window=0.8)
    assert band.low_ratio == pytest.approx(0.63, abs=0.03)
    assert band.high_ratio + band.high_offset / 1.0 == pytest.approx(1.17, abs=0.05)
    assert band.high_offset < 0.08
    lo, hi = band.band(1.0)
    assert lo == pytest.approx(band.low_ratio) and hi == pytest.approx(band.high_ratio + band.high_offset)
    assert band.band(None) == (0.0, band.fallback)


def test_band_arguments_are_checked():
    with pytest.raises(SpeedBandError, match="low_ratio"):
        reach.RelativeSpeedBand(-0.1, 1.0, 0.1)
    with pytest.raises(SpeedBandError, match="window"):
        reach.RelativeSpeedBand(0.5, 1.0, 0.1, window=0.0)
    with pytest.raises(SpeedBandError, match="quantiles"):
        reach.fit_relative_speed_band([], DT, 0.0, 0.9)
    with pytest.raises(SpeedBandError, match="too few"):
        reach.fit_relative_speed_band([], DT)


@pytest.fixture(scope="module")
def band_calibration():
    tracks = changing_speed_walkers(120, np.random.default_rng(5))
    return reach.calibrate(tracks, predictor="bafrs:band", alpha=0.1, max_samples=30, per_track=1)


def test_band_calibration_round_trip_and_online_band(band_calibration, tmp_path):
    cal = band_calibration
    assert len(cal.speed_band) == 6 and cal.speed_band[0] > 0.4
    back = reach.Calibration.load(cal.save(tmp_path / "band.toml"))
    assert back == cal
    online = back.online()
    band = reach.RelativeSpeedBand.from_list(cal.speed_band)
    t = DT * np.arange(9)
    online.observe(t, np.column_stack([1.1 * t, 0.5 + 0 * t]))
    assert online.observed_speed == pytest.approx(1.1)
    assert online.speeds == pytest.approx(band.band(1.1))
    assert online.predictor.human.min_speed == pytest.approx(band.band(1.1)[0])
    assert online.predictor.human.speed == pytest.approx(band.band(1.1)[1])


def test_band_sets_follow_the_person(band_calibration):
    """A person walking on straight at the observed speed is inside the (uncalibrated) band set at every
    look-ahead; a slow walker's sets are smaller than a fast one's, and the fast one's start is left behind (the
    band's lowest speed moves the set's back edge forward)."""
    t = DT * np.arange(9)
    areas = {}
    for v in (0.5, 1.4):
        online = band_calibration.online(calibrated=False)
        online.observe(t, np.column_stack([v * t, 0 * t]))
        occ = online.predict()
        truth = np.column_stack([v * (t[-1] + occ.times - occ.times[0]), 0 * occ.times])
        for k, g in enumerate(occ.sets):
            assert g.contains(shapely.Point(truth[k])), (v, k)
        areas[v] = occ.areas()
        if v == 1.4:
            lo = online.speeds[0]
            # from 2 s on the slowest walker is more than 2 r0 + 1.2 m ahead; by 3.2 s the belief has drifted far
            # enough toward the irrational mode that turning back is allowed and the set reaches the start again
            late = [k for k, tk in enumerate(occ.times - occ.times[0])
                    if lo * tk > 2 * online.r0 + 1.2 and tk <= 2.8 + 1e-9]
            assert late and not any(occ.sets[k].contains(shapely.Point(truth[0])) for k in late)
    assert np.all(areas[0.5][1:] < areas[1.4][1:])


def test_band_calibration_files_are_checked(band_calibration, tmp_path):
    text = band_calibration.save(tmp_path / "band.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text("\n".join(line for line in text.splitlines() if not line.startswith("speed_band")))
    with pytest.raises(CalibrationError, match="needs a speed_band") as exc:
        reach.Calibration.load(bad)
    assert str(bad) in str(exc.value)
    bad.write_text(text.replace("speed_band = [", "speed_band = [-1.0, "))
    with pytest.raises(CalibrationError, match="speed_band"):
        reach.Calibration.load(bad)


def test_online_band_needs_a_factory():
    model = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0)
    band = reach.RelativeSpeedBand(0.5, 1.0, 0.1)
    with pytest.raises(reach.ReachError, match="factory"):
        reach.OnlinePredictor(model, (0.9, 0.1), reach.BAFRSPredictor(model, delta=0.1), speed_band=band)


def test_a_scenario_with_a_band_calibration_predicts_with_the_band(band_calibration, tmp_path):
    from safeplan import load_scenario
    from safeplan.factory import online_predictors
    path = band_calibration.save(tmp_path / "band.toml")
    sc = load_scenario("misspecified_goal")
    object.__setattr__(sc.predictor, "calibration", str(path))     # PredictorConfig.calibration (scenario files)
    kind, onlines = online_predictors(sc)
    assert kind == "bafrs:band" and onlines
    online = onlines[0]
    t = DT * np.arange(4)
    online.observe(t, np.column_stack([0.9 * t, 0 * t]))
    band = reach.RelativeSpeedBand.from_list(band_calibration.speed_band)
    assert online.speeds == pytest.approx(band.band(0.9))
    assert online.predictor.human.min_speed == pytest.approx(band.band(0.9)[0])


def test_speed_scaled_margins_grow_with_the_persons_top_speed():
    """frs:band with speed-scaled scores: the calibrated set is the disk r0 + v_hi (t + q_k), q_k in seconds."""
    tracks = changing_speed_walkers(300, np.random.default_rng(8))
    cal = reach.calibrate(tracks, predictor="frs:band", alpha=0.1, max_samples=100, per_track=1,
                          options={"speed_scaled": True})
    assert cal.speed_scaled and cal.ok
    back = reach.Calibration.from_dict(cal.to_dict())
    assert back.speed_scaled and back == cal
    t = DT * np.arange(9)
    for v in (0.5, 1.5):
        online = cal.online()
        online.observe(t, np.column_stack([v * t, 0 * t]))
        v_hi = online.speeds[1]
        occ = online.predict()
        for k in (2, 8):
            r = cal.r0 + v_hi * (k * DT + cal.margins[k])
            assert occ.sets[k].area == pytest.approx(math.pi * r * r, rel=0.03), (v, k)
    with pytest.raises(reach.ReachError, match="speed band"):
        reach.OnlinePredictor(reach.RationalIrrationalHuman(), (0.9, 0.1), lambda m: None, margins_per_speed=True)
