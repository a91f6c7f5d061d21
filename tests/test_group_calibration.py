"""Calibration that holds in every group (reach.group_conformal, reach.calibrate(coverage="every_group")).

The synthetic people walk at a speed of their group with a heading that does a Gaussian random walk; the
constant-velocity disk then misses by an amount that grows with the speed, so a margin calibrated on mostly slow
people is too small for fast ones. Every track gives one sample (6.4 s long: 3.2 s history, 3.2 s horizon), so the
calibration samples of a group are exchangeable with new tracks drawn the same way.
"""
import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reach
from reach.conformal import CalibrationError, min_samples, wilson_interval
from reach.group_conformal import (
    coverage_guarantee,
    group_labels,
    group_margins,
    stratified_split,
)


@dataclass
class Walker:
    times: np.ndarray
    positions: np.ndarray
    group: str


def walkers(n, speed, group, seed, turn=0.15, dt=0.4, duration=6.4):
    """n tracks of people at `speed` m/s whose heading changes by N(0, turn^2) rad every dt s."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(duration / dt) + 1) * dt
    out = []
    for _ in range(n):
        h = rng.uniform(-math.pi, math.pi) + np.cumsum(rng.normal(0.0, turn, len(t) - 1))
        step = speed * dt * np.column_stack([np.cos(h), np.sin(h)])
        p = np.vstack([rng.uniform(-5, 5, 2), step]).cumsum(axis=0)
        out.append(Walker(t, p, group))
    return out


GROUPS = [("slow_a", 0.5, 100), ("slow_b", 0.7, 100), ("fast", 1.6, 100)]   # (group, speed m/s, tracks)


def training(seed=0):
    return [w for k, (g, v, n) in enumerate(GROUPS) for w in walkers(n, v, g, seed=100 * seed + k)]


def test_every_group_holds_on_a_held_out_fast_group_where_pooled_fails():
    tracks = training()
    pooled = reach.calibrate(tracks, "cv", coverage="pooled", max_samples=None)
    every = reach.calibrate(tracks, "cv", coverage="every_group", max_samples=None)
    assert every.coverage == "every_group" and every.groups == ("slow_a", "slow_b", "fast")
    assert every.group_samples == (50, 50, 50) and every.deciding_groups[-1] == "fast"
    assert np.allclose(every.margins, np.max(every.group_margins, axis=0))
    ev_p = pooled.evaluate(walkers(160, 1.6, "new_fast", seed=999))
    ev_e = every.evaluate(walkers(160, 1.6, "new_fast", seed=999))
    k_p, k_e, n = np.array(ev_p["covered"]), np.array(ev_e["covered"]), np.array(ev_e["n"])
    # pooled: 2 of 3 calibration samples are slow; its quantile is too small for fast people from 1.6 s on
    assert np.all(wilson_interval(k_p, n)[1][4:] < 0.95), k_p / n
    # every_group: the fast group's own quantile, rank 49 of its 50 samples. Given the calibration draw, the
    # coverage of new fast people is Beta(49, 2) distributed (mean 0.96, 1 % quantile 0.875): it must not be
    # significantly below that; the mean over calibration draws is checked in closed form below
    assert np.all(wilson_interval(k_e, n)[1][1:] >= 0.875), k_e / n
    assert np.all(k_e[4:] > k_p[4:])
    assert np.all(np.array(ev_e["area_mean"][4:]) > np.array(ev_p["area_mean"][4:]))


def test_held_out_coverage_in_closed_form():
    """Scores of group g ~ Rayleigh(sigma_g) (the miss distance of an isotropic Gaussian error), so a margin q
    covers a new person of g with probability 1 - exp(-q^2 / (2 sigma_g^2)); averaged over 2000 calibration draws
    the worst-group margin covers a held-out group like the widest one at >= 1 - alpha, the pooled one does not."""
    rng = np.random.default_rng(0)
    sig = {"slow_a": 0.3, "slow_b": 0.4, "fast": 1.0}
    n = {"slow_a": 60, "slow_b": 60, "fast": 30}
    labels = [g for g in sig for _ in range(n[g])]
    scale = np.array([sig[g] for g in labels])
    cov_every, cov_pooled, in_sample = [], [], []
    for _ in range(2000):
        s = rng.rayleigh(scale)[:, None]
        q = group_margins(s, labels, 0.05).margins[0]
        qp = reach.conformal_quantile(s[:, 0], 0.05)
        cov_every.append(1 - math.exp(-q * q / 2))        # the held-out group: sigma 1.0, like "fast"
        cov_pooled.append(1 - math.exp(-qp * qp / 2))
        in_sample.append(min(np.mean(s[np.array(labels) == g, 0] <= q) for g in sig))
    se = np.std(cov_every) / math.sqrt(len(cov_every))
    assert np.mean(cov_every) >= 0.95 - 3 * se
    assert np.mean(cov_every) == pytest.approx(30 / 31, abs=0.01)   # E Beta(30, 1): the fast group decides
    assert np.mean(cov_pooled) < 0.9
    assert min(in_sample) >= 0.95


def test_margins_are_the_largest_group_quantile_and_cover_each_group_in_sample():
    rng = np.random.default_rng(3)
    labels = ["a"] * 40 + ["b"] * 25 + ["c"] * 60
    scale = {"a": 1.0, "b": 3.0, "c": 0.5}
    scores = np.array([rng.exponential(scale[g], 5) for g in labels])
    gm = group_margins(scores, labels, 0.05)
    assert gm.groups == ("a", "b", "c") and gm.n == (40, 25, 60)
    assert np.array_equal(gm.margins, gm.quantiles.max(axis=0))
    lab = np.array(labels)
    for g in gm.groups:
        inside = (scores[lab == g] <= gm.margins).mean(axis=0)
        assert np.all(inside >= 0.95), (g, inside)
    assert gm.deciding == tuple(gm.groups[j] for j in np.argmax(gm.quantiles, axis=0))


@settings(max_examples=60, deadline=None)
@given(sizes=st.lists(st.integers(19, 80), min_size=1, max_size=4),
       alpha=st.sampled_from([0.05, 0.1, 0.2]), seed=st.integers(0, 10_000))
def test_group_quantile_is_the_closed_form_rank(sizes, alpha, seed):
    """q_g = the smallest score s with #(scores <= s) >= (n_g + 1)(1 - alpha), the rank ceil((n_g + 1)(1 - alpha))."""
    rng = np.random.default_rng(seed)
    labels = [f"g{i}" for i, n in enumerate(sizes) for _ in range(n)]
    scores = rng.permutation(len(labels)).astype(float).reshape(-1, 1)   # distinct
    gm = group_margins(scores, labels, alpha)
    lab = np.array(labels)
    for i, n in enumerate(sizes):
        s = scores[lab == f"g{i}", 0]
        need = (n + 1) * (1 - alpha)
        smallest = min(x for x in s if np.sum(s <= x) >= need - 1e-9)
        assert gm.quantiles[i, 0] == smallest
        assert np.sum(s <= smallest) == math.ceil(need - 1e-9)
    assert gm.margins[0] == max(gm.quantiles[:, 0])
    # on the same scores the worst-group margin is never below the pooled quantile
    assert gm.margins[0] >= reach.conformal_quantile(scores[:, 0], alpha)


def test_coverage_guarantee_closed_form():
    assert coverage_guarantee(0.05, 19) == pytest.approx(19 / 20)
    assert coverage_guarantee(0.05, 39) == pytest.approx(38 / 40)
    assert coverage_guarantee(0.05, 40) == pytest.approx(39 / 41)
    assert math.isnan(coverage_guarantee(0.05, 18))
    assert min_samples(0.05) == 19


def test_small_groups_pooled_or_refused():
    scores = np.arange(60.0).reshape(-1, 1)
    labels = ["big"] * 40 + ["x"] * 12 + ["y"] * 8
    gm = group_margins(scores, labels, 0.05)
    assert gm.groups == ("big", "x+y") and gm.n == (40, 20)
    with pytest.raises(CalibrationError, match=r"x \(12 samples\), y \(8 samples\)"):
        group_margins(scores, labels, 0.05, small_groups="error")
    with pytest.raises(CalibrationError, match=r"pooled \(12 samples\) still too few"):
        group_margins(scores[:52], labels[:52], 0.05)
    with pytest.raises(CalibrationError, match="min_group_samples = 5"):
        group_margins(scores, labels, 0.05, min_group=5)
    with pytest.raises(CalibrationError, match="small_groups"):
        group_margins(scores, labels, 0.05, small_groups="drop")


def test_bad_groups_input_names_the_value():
    tracks = walkers(30, 1.0, "a", seed=1)
    with pytest.raises(CalibrationError, match="groups has 3 labels for 30 tracks"):
        reach.calibrate(tracks, "cv", coverage="every_group", groups=["a", "b", "c"])
    bad = ["a"] * 30
    bad[7] = None
    with pytest.raises(CalibrationError, match=r"groups\[7\] = None"):
        reach.calibrate(tracks, "cv", coverage="every_group", groups=bad)
    with pytest.raises(CalibrationError, match="groups must be a sequence"):
        group_labels(tracks, "abc")
    with pytest.raises(CalibrationError, match="track 0 .* has neither"):
        reach.calibrate([(w.times, w.positions) for w in tracks], "cv", coverage="every_group")
    with pytest.raises(CalibrationError, match="'worst'"):
        reach.calibrate(tracks, "cv", coverage="worst")
    with pytest.raises(CalibrationError, match=r"min_group_samples = 3"):
        reach.calibrate(tracks, "cv", coverage="every_group", min_group_samples=3)
    # a group with too few tracks to calibrate, refused by name
    few = tracks + walkers(6, 1.0, "tiny", seed=2)
    with pytest.raises(CalibrationError, match=r"tiny \(3 samples\)"):
        reach.calibrate(few, "cv", coverage="every_group", small_groups="error", max_samples=None)


def test_stratified_split_keeps_every_group_on_both_sides():
    labels = ["a"] * 9 + ["b"] * 2 + ["c"] * 31
    fit, cal = stratified_split(labels, 0.5, seed=4)
    lab = np.array(labels)
    assert sorted(np.concatenate([fit, cal]).tolist()) == list(range(len(labels)))
    for g, n in (("a", 9), ("b", 2), ("c", 31)):
        assert 1 <= np.sum(lab[fit] == g) <= n - 1 and 1 <= np.sum(lab[cal] == g)
    assert np.sum(lab[fit] == "c") == round(0.5 * 31)


def test_save_load_round_trip_and_old_files(tmp_path):
    cal = reach.calibrate(training()[::2], "cv", coverage="every_group", max_samples=None)
    path = cal.save(tmp_path / "cal.toml")
    back = reach.Calibration.load(path)
    assert back == cal
    assert back.group_table()["fast"]["n"] == cal.group_samples[cal.groups.index("fast")]
    assert back.deciding_groups == cal.deciding_groups
    text = path.read_text()
    assert 'coverage = "every_group"' in text and "group_margins = [[" in text
    # a pooled calibration writes none of the new keys; such files (and those from before) load as pooled
    pooled = reach.calibrate(training()[::4], "cv", max_samples=30)
    p2 = pooled.save(tmp_path / "pooled.toml")
    assert "group" not in p2.read_text() and "coverage" not in p2.read_text()
    old = reach.Calibration.load(p2)
    assert old.coverage == "pooled" and old.groups == () and old.deciding_groups == ()
    # malformed group keys: the file and the key are named
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("group_samples = [", "group_samples = [-4, "))
    with pytest.raises(CalibrationError, match="bad.toml: group_samples"):
        reach.Calibration.load(bad)
    bad.write_text(text.replace('coverage = "every_group"', 'coverage = "every"'))
    with pytest.raises(CalibrationError, match="bad.toml: coverage = 'every'"):
        reach.Calibration.load(bad)


def test_the_protocol_groups_are_the_training_scenes():
    from safeplan.evaluation import calibrate_scenes, scene_group
    assert scene_group("students001") == scene_group("students003") == "univ"
    assert scene_group("uni_examples") == "uni_examples" and scene_group("biwi_eth") == "biwi_eth"
    cal = calibrate_scenes(["crowds_zara03", "uni_examples", "students003"], "cv", max_samples=25)
    assert cal.coverage == "every_group" and cal.groups == ("crowds_zara03", "uni_examples", "univ")
    assert cal.group_samples == (25, 25, 25) and cal.n_calibration == 75
    assert np.allclose(cal.margins, np.max(cal.group_margins, axis=0))


def test_merged_runs_pool_their_scenes_and_the_page_keeps_its_notes(tmp_path):
    from safeplan.evaluation import merge_results, write_results_page

    def ev(covered, n):
        return {"lookahead": [0.0, 0.4], "n": [n, n], "covered": [n, covered], "coverage": [1.0, covered / n],
                "area_mean": [1.0, 2.0]}
    cal = {"speed": 1.0, "sigma": 0.2, "prior": [0.9, 0.1], "margins": [0.0, 0.5], "n_calibration": 40,
           "coverage": "every_group", "groups": ["a", "b"], "group_samples": [40, 30],
           "group_margins": [[0.0, 0.2], [0.0, 0.5]]}
    a = {"cv": {"scenes": {"univ": ev(90, 100)}, "calibrations": {"univ": cal}, "cpu_seconds": {"univ": [1, 1]}}}
    b = {"cv": {"scenes": {"biwi_eth": ev(45, 50)}, "calibrations": {"biwi_eth": cal},
                "cpu_seconds": {"biwi_eth": [1, 1]}}}
    m = merge_results([a, b])
    assert list(m["cv"]["scenes"]) == ["biwi_eth", "univ"]                  # the protocol's order
    assert m["cv"]["pooled"]["covered"] == [150, 135] and m["cv"]["pooled"]["n"] == [150, 150]
    page = tmp_path / "p.md"
    page.write_text("# old\n\nold tables\n\n## Reading the numbers\n\nhand-written text\n")
    write_results_page(m, page, "cmd")
    text = page.read_text()
    assert "old tables" not in text and text.endswith("## Reading the numbers\n\nhand-written text\n")
    assert "| cv | biwi_eth | 2, 30 | b |" in text                              # the deciding training scene


def test_cli_calibrate_every_group_by_default_and_pooled_on_request(tmp_path, capsys):
    from safeplan.cli import main
    out = tmp_path / "g.toml"
    argv = ["calibrate", "--train", "crowds_zara03", "uni_examples", "--predictor", "cv", "--max-samples", "20",
            "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "deciding group per look-ahead" in text and "uni_examples" in text
    cal = reach.Calibration.load(out)
    assert cal.coverage == "every_group" and cal.group_samples == (20, 20)
    assert main(argv[:-2] + ["--coverage", "pooled", "--out", str(tmp_path / "p.toml")]) == 0
    pooled = reach.Calibration.load(tmp_path / "p.toml")
    assert pooled.coverage == "pooled" and pooled.groups == () and pooled.n_calibration == 20
