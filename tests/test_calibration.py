"""Split conformal calibration (reach.calibrate): coverage on synthetic tracks of a known generating model,
the exact finite-sample law of the conformal quantile, parameter fits, samples, and the file round trip."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import reach
from reach.calibration import fit_heading_mixture
from reach.conformal import CalibrationError, conformal_rank, make_samples, split_tracks


def turning_walkers(n_tracks, rng, n_points=17, dt=0.4, turn=0.2):
    """Tracks of people walking at a speed of their own (U(0.6, 1.6) m/s) whose heading does a random walk
    (turn rad per step): one generating model, so every sample is exchangeable with every other."""
    tracks = []
    for _ in range(n_tracks):
        v = rng.uniform(0.6, 1.6)
        h = rng.uniform(-math.pi, math.pi) + np.cumsum(rng.normal(0.0, turn, n_points - 1))
        steps = v * dt * np.column_stack([np.cos(h), np.sin(h)])
        pos = np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]) + rng.uniform(-5, 5, 2)
        tracks.append((dt * np.arange(n_points), pos))
    return tracks


@pytest.fixture(scope="module")
def cv_calibration():
    rng = np.random.default_rng(7)
    return reach.calibrate(turning_walkers(800, rng), predictor="cv", alpha=0.05, max_samples=None, per_track=1)


def test_conformal_coverage_on_exchangeable_tracks(cv_calibration):
    """One sample per track on both sides: the coverage of fresh tracks at every look-ahead is >= 1 - alpha
    within sampling error, and where the margin is positive not far above it (the conformal coverage is then at
    most 1 - alpha + 1/(n + 1); with a zero margin the uninflated set already covers more)."""
    cal = cv_calibration
    n = cal.n_calibration
    assert n == 400 and cal.ok
    test = turning_walkers(2000, np.random.default_rng(8))
    ev = cal.evaluate(test)
    cov = np.asarray(ev["coverage"][1:])
    grown = np.asarray(cal.margins[1:]) > 0
    assert grown.sum() >= 6
    # given the calibration set, the coverage is Beta(r, n + 1 - r) (mean r / (n + 1)); plus the test's binomial
    r = conformal_rank(n, 0.05)
    sd = math.sqrt(r / (n + 1) * (1 - r / (n + 1)) / (n + 2) + 0.95 * 0.05 / len(test))
    assert np.all(cov >= 0.95 - 4 * sd), cov
    assert np.all(cov[grown] <= 0.95 + 1 / (n + 1) + 4 * sd), cov
    assert abs(cov[grown].mean() - r / (n + 1)) < 2.5 * sd
    # the margins grow with the look-ahead (the heading random walk spreads the people)
    assert np.all(np.diff(np.asarray(cal.margins)[1:][grown]) > 0)


def test_uncalibrated_sets_undercover_so_the_test_above_means_something(cv_calibration):
    test = turning_walkers(500, np.random.default_rng(9))
    base = reach.Calibration(**{**cv_calibration.to_dict(), "prior": tuple(cv_calibration.prior),
                                "margins": (0.0,) * len(cv_calibration.margins)})
    cov = np.asarray(base.evaluate(test)["coverage"])
    assert cov[-1] < 0.5


def test_conformal_quantile_has_the_exact_finite_sample_coverage():
    """Scores Exp(1): the coverage of q is 1 - exp(-q); its mean over calibration sets is exactly
    r / (n + 1), r = ceil((n + 1)(1 - alpha)) (the r-th order statistic of n uniforms has mean r / (n + 1))."""
    rng = np.random.default_rng(0)
    n, alpha = 50, 0.05
    q = reach.conformal_quantile(rng.exponential(size=(4000, n)).T, alpha)
    cover = 1 - np.exp(-q)
    r = conformal_rank(n, alpha)
    assert r == 49
    assert cover.mean() == pytest.approx(r / (n + 1), abs=0.0015)
    assert cover.mean() >= 1 - alpha


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 100, allow_nan=False), min_size=0, max_size=60), st.floats(0.01, 0.5))
def test_conformal_quantile_is_the_right_order_statistic(scores, alpha):
    s = np.array(scores)
    q = reach.conformal_quantile(s, alpha)
    r = math.ceil((len(s) + 1) * (1 - alpha) - 1e-12)
    if r > len(s):
        assert q == math.inf
    else:
        assert q in s
        assert np.sum(s <= q) >= r and np.sum(s < q) < r


def test_calibrated_full_frs_is_the_speed_quantile():
    """Straight walkers at speeds U(0.5, 1.5): the calibrated full-FRS disk (shrink allowed) at look-ahead t has
    the radius q_0.95(speed) t = 1.45 t (within the calibration's sampling error and the grid's margin)."""
    rng = np.random.default_rng(3)
    tracks = []
    for _ in range(700):
        v, h = rng.uniform(0.5, 1.5), rng.uniform(-math.pi, math.pi)
        t = 0.4 * np.arange(17)
        tracks.append((t, np.column_stack([v * t * math.cos(h), v * t * math.sin(h)])))
    cal = reach.calibrate(tracks, predictor="frs", alpha=0.05, shrink=True, max_samples=None, per_track=1,
                          speed_quantile=0.5)
    online = cal.online()
    online.observe([0.0, 0.4], [[0.0, 0.0], [0.4, 0.0]])
    occ = online.predict()
    for k in (4, 8):
        tau = 0.4 * k
        radius = math.sqrt(occ.sets[k].area / math.pi)
        assert radius == pytest.approx(1.45 * tau, abs=0.03 + 0.05 * tau)
    assert cal.margins[-1] > 0           # the median speed alone under-covers at 3.2 s: the margin grows it


def test_heading_mixture_fit_recovers_the_generating_parameters():
    rng = np.random.default_rng(2)
    n = 20000
    rational = rng.random(n) < 0.8
    d = np.where(rational, rng.normal(0.0, 0.3, n), rng.uniform(-math.pi, math.pi, n))
    sigma, w = fit_heading_mixture(reach.wrap_angle(d))
    assert sigma == pytest.approx(0.3, abs=0.01) and w == pytest.approx(0.8, abs=0.015)


def test_samples_windows_and_interpolated_truth():
    t = 0.4 * np.arange(20)
    track = (t, np.column_stack([t, 2 * t]))          # 1 m/s in x, 2 m/s in y
    one = make_samples([track], history=3.2, horizon=3.2, step=0.4)
    assert len(one) == 1 and len(one[0].obs_times) == 8 and one[0].obs_times[-1] == pytest.approx(3.2)
    dense = make_samples([track], history=3.2, horizon=3.2, step=0.4, stride=0.4)
    assert [s.obs_times[-1] for s in dense] == pytest.approx([3.2, 3.6, 4.0, 4.4])
    # irregular sampling (biwi_eth: 0.667 s): the truth at t0 + 0.4 k is interpolated on the straight line
    te = np.arange(12) * (2 / 3)
    s = make_samples([(te, np.column_stack([te, -te]))], history=3.2, horizon=3.2, step=0.4)[0]
    look = s.obs_times[-1] + 0.4 * np.arange(9)
    assert np.allclose(s.truth, np.column_stack([look, -look]))


def test_split_is_by_track():
    fit, cal = split_tracks(101, 0.5, seed=4)
    assert len(fit) + len(cal) == 101 and not set(fit) & set(cal)


def test_too_few_calibration_samples_say_so():
    tracks = turning_walkers(20, np.random.default_rng(5))
    cal = reach.calibrate(tracks, predictor="cv", alpha=0.05, per_track=1)
    assert cal.n_calibration == 10 and not cal.ok and math.isinf(cal.margins[-1])
    with pytest.raises(CalibrationError, match="fewer than the 19"):
        cal.online()


def test_save_load_round_trip(cv_calibration, tmp_path):
    path = cv_calibration.save(tmp_path / "cal.toml")
    back = reach.Calibration.load(path)
    assert back == cv_calibration
    with pytest.raises(CalibrationError, match="exists"):
        cv_calibration.save(path)
    inf_cal = reach.Calibration(**{**cv_calibration.to_dict(), "prior": tuple(cv_calibration.prior),
                                   "margins": (0.0,) * 8 + (math.inf,)})
    assert reach.Calibration.load(inf_cal.save(tmp_path / "inf.toml")).margins[-1] == math.inf


@pytest.mark.parametrize("edit, message", [("alpha = 0.05\n", "missing key 'alpha'"),
                                           ('predictor = "cv"', "is not one of"),
                                           ("step = 0.4", "must be a float"),
                                           ("shrink = false", "unknown keys")])
def test_bad_calibration_files_name_the_key(cv_calibration, tmp_path, edit, message):
    text = cv_calibration.save(tmp_path / "cal.toml").read_text()
    replacement = {"alpha = 0.05\n": "", 'predictor = "cv"': 'predictor = "magic"', "step = 0.4": 'step = "x"',
                   "shrink = false": "shrink = false\nbogus = 1"}[edit]
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(edit, replacement, 1))
    with pytest.raises(CalibrationError, match=message) as exc:
        reach.Calibration.load(bad)
    assert str(bad) in str(exc.value)


def test_bad_input_gets_our_errors():
    tracks = turning_walkers(10, np.random.default_rng(6))
    with pytest.raises(CalibrationError, match="alpha"):
        reach.calibrate(tracks, predictor="cv", alpha=1.5)
    with pytest.raises(CalibrationError, match="not one of"):
        reach.calibrate(tracks, predictor="magic")
    with pytest.raises(CalibrationError, match="track 1"):
        reach.calibrate([tracks[0], (np.array([0.0, 0.0]), np.zeros((2, 2)))], predictor="cv")
    with pytest.raises(CalibrationError, match="not options"):
        reach.calibrate(tracks, predictor="cv", options={"delta": 0.1})


def test_a_calibration_file_loads_the_belief_grid_it_was_fitted_with(tmp_path):
    """reach.BAFRSPredictor's own default for two hypotheses is 61 belief cells with "least": a shipped file,
    fitted before, records 11 cells and no belief_estimate, and its predictor is the one it was fitted with (11
    cells, the bound, no allowance); a file without belief_cells gets the kind's 11, and a recorded
    belief_estimate survives a save / load round trip. New calibrations record both keys."""
    from pathlib import Path

    from reach.calibration_kinds import PREDICTORS
    assert reach.BAFRSPredictor(reach.RationalIrrationalHuman(sigma=0.3, speed=1.0), delta=0.1).belief_cells == 61
    path = Path(__file__).resolve().parent.parent / "safeplan" / "sweeps" / "calibrations" / "bafrs-biwi_eth.toml"
    text = path.read_text()
    assert "belief_estimate" not in text and "belief_cells = 11" in text
    cal = reach.Calibration.load(path)
    pred = cal.factory()(cal.model())
    assert (pred.belief_cells, pred.belief_estimate, pred.belief_margin) == (11, "bound", 0.0)
    assert pred.grid_for((0.0, 0.0), cal.horizon).shape[2] == 11
    without = dict(cal.options)
    del without["belief_cells"]
    bare = reach.Calibration(**{**cal.to_dict(), "prior": tuple(cal.prior), "options": without})
    assert bare.factory()(bare.model()).belief_cells == 11
    for kind in ("bafrs", "bafrs:band"):
        assert PREDICTORS[kind][1]["belief_cells"] == 11 and PREDICTORS[kind][1]["belief_estimate"] == "bound"
    least = reach.Calibration(**{**cal.to_dict(), "prior": tuple(cal.prior),
                                 "options": {**PREDICTORS["bafrs"][1], **cal.options, "belief_estimate": "least"}})
    saved = least.save(tmp_path / "least.toml")
    assert 'belief_estimate = "least"' in saved.read_text() and "belief_cells = 11" in saved.read_text()
    back = reach.Calibration.load(saved)
    assert back.factory()(back.model()).belief_estimate == "least"
