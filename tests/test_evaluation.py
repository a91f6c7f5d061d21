"""The leave-one-scene-out protocol (safeplan.evaluation) and its two CLI commands, on the shipped recordings."""
import json
import math

import numpy as np
import pytest

import reach
from safeplan.cli import main
from safeplan.evaluation import (TEST_SCENES, TRAIN_ONLY, EvaluationError, pool, scene_tracks, scene_files,
                                 training_files)
from safeplan.recorded import SCENES


def test_folds_leave_exactly_the_test_scene_out():
    assert set(TEST_SCENES) == {"biwi_eth", "biwi_hotel", "univ", "crowds_zara01", "crowds_zara02"}
    for test in TEST_SCENES:
        held, train = set(scene_files(test)), set(training_files(test))
        assert held and not held & train and held | train == set(SCENES)
        assert set(TRAIN_ONLY) <= train
    assert scene_files("univ") == ("students001", "students003")
    with pytest.raises(EvaluationError, match="not one of"):
        scene_files("atlantis")


def test_recordings_ship_with_the_package():
    tracks = scene_tracks(["biwi_eth"])
    assert len(tracks) > 300
    steps = np.concatenate([np.diff(t.times) for t in tracks])
    assert np.min(steps) == pytest.approx(2 / 3)          # biwi_eth: 0.667 s per row step


def test_evaluation_of_the_cv_disk_equals_geometry_by_hand():
    """The calibrated CV set is the disk of radius r0 + q_k around x + v k step (v the last displacement over
    its duration): its coverage computed by reach must equal the point-to-centre distances by hand."""
    train = scene_tracks(["crowds_zara03"])
    cal = reach.calibrate(train, predictor="cv", max_samples=150)
    assert cal.ok and 100 <= cal.n_calibration <= 150
    test = scene_tracks(["crowds_zara01"])
    ev = cal.evaluate(test, max_samples=80, seed=1)
    samples = reach.conformal.subsample(reach.make_samples(test, 3.2, 3.2, 0.4), 80, 1)
    covered = np.zeros(9, dtype=int)          # inside the exact disk
    loose = np.zeros(9, dtype=int)            # inside the disk 0.3 % larger (the polygon may hold a little more)
    for s in samples:
        v = (s.obs_positions[-1] - s.obs_positions[-2]) / (s.obs_times[-1] - s.obs_times[-2])
        centers = s.obs_positions[-1] + 0.4 * np.arange(9)[:, None] * v
        d = np.hypot(*(s.truth - centers).T)
        radius = cal.r0 + np.asarray(cal.margins)
        covered += d <= radius
        loose += d <= radius * 1.003 + 1e-9
    assert np.all(covered <= ev["covered"]) and np.all(np.asarray(ev["covered"]) <= loose)
    assert np.sum(loose - covered) <= 2
    cov = np.asarray(ev["coverage"])
    assert np.all(np.asarray(ev["wilson_lo"]) <= cov + 1e-12) and np.all(cov <= np.asarray(ev["wilson_hi"]) + 1e-12)
    assert ev["area_mean"][-1] == pytest.approx(math.pi * (cal.r0 + cal.margins[-1]) ** 2, rel=0.01)


def test_pool_adds_counts_and_weights_areas():
    a = {"lookahead": [0, 1], "n": [10, 10], "covered": [10, 9], "area_mean": [1.0, 2.0]}
    b = {"lookahead": [0, 1], "n": [30, 30], "covered": [30, 24], "area_mean": [1.0, 4.0]}
    p = pool([a, b])
    assert p["covered"] == [40, 33] and p["coverage"][1] == pytest.approx(33 / 40)
    assert p["area_mean"][1] == pytest.approx((10 * 2 + 30 * 4) / 40)


def test_cli_calibrate_and_evaluate(tmp_path, capsys):
    cal_file = tmp_path / "cal.toml"
    argv = ["calibrate", "--train", "crowds_zara03", "--predictor", "cv", "--max-samples", "60", "--out",
            str(cal_file)]
    assert main(argv) == 0
    assert "wrote" in capsys.readouterr().out
    cal = reach.Calibration.load(cal_file)
    assert cal.predictor == "cv" and cal.n_calibration == 60 and "crowds_zara03" in cal.data and cal.ok
    assert main(argv) == 2                                    # never overwrites without --force
    assert "exists" in capsys.readouterr().err
    assert main(["evaluate-prediction", "--cal", str(cal_file), "--test", "crowds_zara02", "--max-samples", "30",
                 "--json"]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["test"] == "crowds_zara02" and ev["n"][0] == 30 and len(ev["coverage"]) == 9
    assert (tmp_path / "cal-crowds_zara02.png").stat().st_size > 1000
    bad = tmp_path / "bad.toml"
    bad.write_text("predictor = 3\n")
    assert main(["evaluate-prediction", "--cal", str(bad), "--test", "biwi_eth"]) == 2
    assert "bad.toml: predictor = 3 must be a str" in capsys.readouterr().err
