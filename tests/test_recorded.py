"""safeplan.recorded: the ETH/UCY recordings, the windows the robot crosses, and one recorded episode."""
from __future__ import annotations

import math

import numpy as np
import pytest

from safeplan import recorded
from safeplan.scenario import scenario_from_dict



def test_time_steps_follow_frame_ids_and_biwi_eth_is_slower():
    eth = recorded.load_recording("biwi_eth")
    hotel = recorded.load_recording("biwi_hotel")
    assert math.isclose(eth.step, 2 / 3) and math.isclose(hotel.step, 0.4)
    raw = np.loadtxt(recorded.ethucy_dir() / "biwi_eth.txt")
    first = raw[raw[:, 1] == raw[0, 1]]
    track = next(t for t in eth.tracks if t.pid == str(int(raw[0, 1])))
    assert np.allclose(track.times, np.sort(first[:, 0]) * (2 / 3) / 10)     # frame ids x step, gaps kept
    # with the right step the median walking speed is plausible (1.47 m/s per the data README)
    assert 1.2 < np.median(np.concatenate([t.speeds() for t in eth.tracks])) < 1.7


@pytest.mark.parametrize("scene", recorded.SCENES)
def test_every_recording_loads(scene):
    rec = recorded.load_recording(scene)
    assert len(rec.tracks) > 100
    assert all(np.all(np.diff(t.times) > 0) for t in rec.tracks)
    assert 0.3 < rec.speed_percentile(50) < 1.8


@pytest.fixture(scope="module")
def windows():
    return recorded.window_scenarios(scenes=["crowds_zara01", "students003"], windows=2)


def test_windows_make_valid_scenarios_whose_straight_path_meets_people(windows):
    assert len(windows) == 4
    assert len({w.key for w in windows}) == 4
    for w in windows:
        sc = scenario_from_dict(w.data, source=w.label)
        assert 1 <= len(sc.humans) <= 6
        assert all(h.behaviour.kind == "replay" and h.model.nominal == "observed" for h in sc.humans)
        # replay the straight path at the cruise speed (0.8 v_max) and find the people it meets
        start, goal = np.array(sc.robot.start[:2]), np.array(sc.robot.goal)
        length = np.hypot(*(goal - start))
        speed = 0.8 * sc.robot.v_max
        t = np.arange(0.0, length / speed, 0.1)
        r = start + np.minimum(t * speed, length)[:, None] * (goal - start) / length
        met = 0
        for h in sc.humans:
            ht = np.array(h.behaviour.track_times)
            hp = np.array(h.behaviour.track_positions)
            on = (t >= ht[0]) & (t <= ht[-1])
            pos = np.column_stack([np.interp(t, ht, hp[:, k]) for k in range(2)])
            met += bool(np.any(on & (np.hypot(*(pos - r).T) < 1.0)))
        assert met >= 1, w.label
        assert math.isclose(sc.robot.start[2], math.atan2(*(goal - start)[::-1]), abs_tol=1e-9)


def test_windows_do_not_overlap_and_are_deterministic(windows):
    again = recorded.window_scenarios(scenes=["crowds_zara01", "students003"], windows=2)
    assert [w.key for w in again] == [w.key for w in windows]
    for scene in ("crowds_zara01", "students003"):
        t0 = sorted(w.t0 for w in windows if w.scene == scene)
        assert t0[1] - t0[0] >= 12.0


def test_dense_scenes_are_thinned_to_the_nearest_people(windows):
    dense = [w for w in windows if w.scene == "students003"]
    assert all(len(w.people) == 6 for w in dense)
    assert any(w.thinned > 0 for w in dense)


def test_bad_requests_are_clear():
    with pytest.raises(recorded.RecordingError, match="scenes: 'nowhere' is not one of"):
        recorded.window_scenarios(scenes=["nowhere"])
    with pytest.raises(recorded.RecordingError, match="windows: must be a positive integer"):
        recorded.window_scenarios(windows=0)
    with pytest.raises(recorded.RecordingError, match="model_speed"):
        recorded.window_scenarios(scenes=["biwi_eth"], model_speed="fast")


def test_a_short_recorded_episode_scores_coverage(windows):
    from safeplan.metrics import compute_metrics
    from safeplan.simulate import simulate
    data = dict(windows[0].data, run=dict(windows[0].data["run"], duration=1.5))
    ep = simulate(scenario_from_dict(data, source="short"), predictor="frs", planner="spline")
    m = compute_metrics(ep)
    assert m["coverage"] is not None and 0.5 <= m["coverage"] <= 1.0
    assert 0.8 < m["conservativeness"] < 1.3           # the full FRS against its own analytic disk
