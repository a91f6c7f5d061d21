"""The lead-in of the recorded windows (`lead_in` of `safeplan.recorded.window_scenarios`): people who would appear
next to the robot walk into view along their first velocity; the recorded samples stay as recorded."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safeplan import recorded

SCENES = ["biwi_eth", "crowds_zara01"]
LEAD_IN = 1.5


@pytest.fixture(scope="module")
def both():
    plain = recorded.window_scenarios(scenes=SCENES, windows=2, clear_for_lead_in=LEAD_IN)
    lead = recorded.window_scenarios(scenes=SCENES, windows=2, lead_in=LEAD_IN)
    return plain, lead


def _raw_tracks(scene):
    rec = recorded.load_recording(scene)
    return rec, {tr.pid: tr for tr in rec.tracks}


def test_same_windows_and_people_but_own_keys_and_labels(both):
    plain, lead = both
    assert len(plain) == len(lead) > 0
    for a, b in zip(plain, lead):
        assert (a.scene, a.t0, a.start, a.goal, a.people) == (b.scene, b.t0, b.start, b.goal, b.people)
        assert [h["name"] for h in a.data["humans"]] == [h["name"] for h in b.data["humans"]]
        assert b.key == a.key + f",lead_in={LEAD_IN:g}" and b.label == a.label + f"+lead{LEAD_IN:g}s"


def test_the_recorded_part_stays_sample_for_sample(both):
    plain, lead = both
    for a, b in zip(plain, lead):
        for ha, hb in zip(a.data["humans"], b.data["humans"]):
            ta, pa = ha["behaviour"]["times"], ha["behaviour"]["positions"]
            tb, pb = hb["behaviour"]["times"], hb["behaviour"]["positions"]
            assert tb[len(tb) - len(ta):] == ta and pb[len(pb) - len(pa):] == pa


def test_only_tracks_starting_after_t0_minus_one_second_are_extended(both):
    _, lead = both
    extended = kept = 0
    for w in lead:
        rec, by_id = _raw_tracks(w.scene)
        for h in w.data["humans"]:
            tr = by_id[h["name"][len("ped"):]]
            late = tr.times[0] > w.t0 - 1.0 + 1e-9
            src = h["behaviour"]["source"]
            assert ("extended backward" in src) == late, src
            t = np.asarray(h["behaviour"]["times"])
            if late:
                extended += 1
                assert t[0] == pytest.approx(tr.times[0] - w.t0 - LEAD_IN, abs=1e-4)
                assert f"extended backward {LEAD_IN:g} s" in src
            else:
                kept += 1      # present at t0 - 1 s: starts where the recording's cut does
                assert t[0] >= -1.0 - rec.step - 1e-4 and t[0] <= -1.0 + 1e-4
    assert extended > 0 and kept > 0


def test_the_extension_is_a_straight_line_at_the_first_velocity(both):
    _, lead = both
    for w in lead:
        rec, by_id = _raw_tracks(w.scene)
        for h in w.data["humans"]:
            tr = by_id[h["name"][len("ped"):]]
            if tr.times[0] <= w.t0 - 1.0 + 1e-9:
                continue
            # the first velocity from the raw recording: first to third sample
            v = (tr.positions[2] - tr.positions[0]) / (tr.times[2] - tr.times[0])
            t = np.asarray(h["behaviour"]["times"]) + w.t0
            p = np.asarray(h["behaviour"]["positions"])
            head = t < tr.times[0] - 1e-3     # scenario times are rounded to 0.1 ms
            assert head.sum() == math.ceil(LEAD_IN / rec.step - 1e-9)
            expect = tr.positions[0] + (t[head] - tr.times[0])[:, None] * v
            np.testing.assert_allclose(p[head], expect, atol=2e-4)
            assert np.all(np.diff(t) > 0) and np.max(np.diff(t[head.sum() - 1:])) <= rec.step + 1e-4
            # the scenario's speed is still the fastest recorded step (the extension walks at an average of two)
            recorded_part = p[~head]
            fastest = np.max(np.hypot(*np.diff(recorded_part, axis=0).T) / np.diff(t[~head]))
            assert h["speed"] == pytest.approx(max(fastest, 0.1), abs=2e-3)


def test_zero_lead_in_is_the_default():
    a = recorded.window_scenarios(scenes=["biwi_hotel"], windows=1)
    b = recorded.window_scenarios(scenes=["biwi_hotel"], windows=1, lead_in=0)
    assert a[0].key == b[0].key and a[0].data == b[0].data and "lead_in" not in a[0].key
    assert all("extended" not in h["behaviour"]["source"] for h in a[0].data["humans"])


@pytest.mark.parametrize("bad", [-0.5, float("nan"), float("inf"), True, "1.5", 12.5])
def test_bad_lead_in_names_the_key(bad):
    with pytest.raises(recorded.RecordingError, match=r"lead_in: must be a number of seconds from 0 to the "
                                                      r"duration \(12 s\), got"):
        recorded.window_scenarios(scenes=["biwi_hotel"], windows=1, duration=12.0, lead_in=bad)


def test_a_sweep_file_with_a_bad_lead_in_names_the_table(tmp_path):
    from safeplan.sweep import SweepError, load_sweep
    f = tmp_path / "s.toml"
    f.write_text('name = "s"\n[[recorded]]\nscenes = ["biwi_hotel"]\nwindows = 1\nlead_in = -1.0\n'
                 '[[axes]]\nplanner = ["nlp"]\n')
    with pytest.raises(SweepError, match=r"recorded\[0\]: lead_in: must be"):
        load_sweep(f)


def test_a_lead_in_sweep_never_shares_episode_ids_with_the_plain_one():
    from safeplan.sweep import find_sweep, load_sweep
    plain = load_sweep(find_sweep("recorded_loop_every_group"))
    lead = load_sweep(find_sweep("recorded_loop_every_group_lead_in"))
    assert len(plain.episodes) == len(lead.episodes) == 80
    assert not {e.episode_id for e in plain.episodes} & {e.episode_id for e in lead.episodes}
    assert all(label.endswith("+lead1.5s") for label in lead.scenarios)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 8), lead_in=st.floats(0.0, 5.0), step=st.floats(0.05, 1.0),
       seed=st.integers(0, 2 ** 31 - 1))
def test_extend_backward_keeps_the_track_and_adds_a_line(n, lead_in, step, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.1, 1.0, n)) - 3.0
    p = rng.normal(0.0, 3.0, (n, 2))
    t2, p2, v = recorded.extend_backward(t, p, lead_in, step)
    k = min(3, n) - 1
    np.testing.assert_allclose(v, (p[k] - p[0]) / (t[k] - t[0]))
    m = len(t2) - n
    np.testing.assert_array_equal(t2[m:], t)
    np.testing.assert_array_equal(p2[m:], p)
    assert m == max(0, math.ceil(lead_in / step - 1e-9))
    if m == 0:
        return
    assert t2[0] == pytest.approx(t[0] - lead_in) and np.all(np.diff(t2) > 0)
    assert np.all(np.diff(t2[:m + 1]) <= step + 1e-9)
    np.testing.assert_allclose(p2[:m], p[0] + (t2[:m] - t[0])[:, None] * v, atol=1e-9)


def test_a_track_of_one_sample_has_no_first_velocity():
    with pytest.raises(recorded.RecordingError, match="two samples"):
        recorded.first_velocity([0.0], [[1.0, 2.0]])
