"""safeplan.recorded: the ETH/UCY recordings, the windows the robot crosses, and one recorded episode."""
from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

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


# -- the parser: every bad row is refused naming the file and the line -----------------------------------------

GOOD_ROWS = ["10\t1.0\t0.0\t0.0", "20\t1.0\t0.5\t0.0", "30\t1.0\t1.0\t0.0",
             "10\t2.0\t3.0\t3.0", "20\t2.0\t3.0\t3.4", "30\t2.0\t3.0\t3.8"]


def _scene_file(tmp_path, lines, scene="biwi_hotel"):
    folder = tmp_path / "ethucy"
    folder.mkdir(exist_ok=True)
    f = folder / f"{scene}.txt"
    f.write_text("\n".join(lines) + "\n")
    return folder, f


def _refused(tmp_path, lines, match):
    folder, f = _scene_file(tmp_path, lines)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                      # no numpy warning on the way
        with pytest.raises(recorded.RecordingError) as exc:
            recorded.load_recording("biwi_hotel", str(folder))
    msg = str(exc.value)
    assert str(f) in msg, msg
    assert re.search(match, msg), msg
    return msg


def test_a_clean_file_loads_into_its_tracks(tmp_path):
    folder, _ = _scene_file(tmp_path, GOOD_ROWS)
    rec = recorded.load_recording("biwi_hotel", str(folder))
    assert [t.pid for t in rec.tracks] == ["1", "2"]
    assert np.allclose(rec.tracks[0].times, [0.4, 0.8, 1.2]) and np.allclose(rec.tracks[1].positions[:, 1],
                                                                             [3.0, 3.4, 3.8])
    assert all(math.isfinite(v) for v in rec.extent)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_nan_or_inf_position_names_the_line(tmp_path, bad):
    rows = list(GOOD_ROWS)
    rows[4] = f"20\t2.0\t3.0\t{bad}"
    _refused(tmp_path, rows, r"line 5: y is not a finite number")


def test_duplicated_frame_names_both_lines(tmp_path):
    rows = GOOD_ROWS + ["20\t1.0\t0.5\t0.0"]
    _refused(tmp_path, rows, r"lines 2 and 7: pedestrian 1 appears twice in frame 20")


def test_implausible_jump_names_the_rows(tmp_path):
    rows = list(GOOD_ROWS)
    rows[1] = "20\t1.0\t1e9\t0.0"
    msg = _refused(tmp_path, rows, r"lines 1 and 2: pedestrian 1 moves 1e\+09 m in 0.4 s")
    assert "faster than the plausible 10 m/s" in msg


def test_empty_file_and_short_lines(tmp_path):
    _refused(tmp_path, [""], r"holds no rows 'frame ped x y'")
    _refused(tmp_path, GOOD_ROWS[:2] + ["30 1.0 2.0"], r"line 3: expected 4 columns 'frame ped x y', got 3")
    _refused(tmp_path, GOOD_ROWS[:2] + ["30 1.0 two 2.0"], r"line 3: expected 4 numbers")
    with pytest.raises(recorded.RecordingError, match="no such recording"):
        recorded.load_recording("biwi_hotel", str(tmp_path / "nowhere"))


@st.composite
def _recordings(draw):
    """Rows of 1-3 people walking under 3 m/s (0.04 s per frame id), then some rows made NaN, infinite,
    duplicated or jumped far away, in shuffled line order."""
    rows = []
    for ped in range(1, draw(st.integers(1, 3)) + 1):
        f0 = 10 * draw(st.integers(0, 20))
        x, y = draw(st.floats(-10, 10)), draw(st.floats(-10, 10))
        for k in range(draw(st.integers(2, 6))):
            gap = 10 * draw(st.integers(1, 3)) if k else 0
            f0 += gap
            x += draw(st.floats(-1, 1)) * gap / 10 * 0.4 * 2.0 / math.sqrt(2)
            y += draw(st.floats(-1, 1)) * gap / 10 * 0.4 * 2.0 / math.sqrt(2)
            rows.append([float(f0), float(ped), x, y])
    for _ in range(draw(st.integers(0, 2))):
        kind = draw(st.sampled_from(["nan", "inf", "dup", "jump"]))
        i = draw(st.integers(0, len(rows) - 1))
        if kind == "dup":
            rows.append(list(rows[i]))
        elif kind == "jump":
            rows[i][2] += draw(st.sampled_from([1e3, -1e6, 1e9]))
        else:
            rows[i][draw(st.integers(0, 3))] = math.nan if kind == "nan" else math.inf
    order = draw(st.permutations(range(len(rows))))
    return [rows[j] for j in order]


def _bad_lines(rows, frame_seconds):
    """Line numbers (1-based) of rows that break a rule, by the rules' definitions."""
    bad = {n for n, r in enumerate(rows, 1) if not all(math.isfinite(v) for v in r)}
    if bad:
        return bad
    seen = {}
    for n, r in enumerate(rows, 1):
        seen.setdefault((r[0], r[1]), []).append(n)
    bad = {n for lines in seen.values() if len(lines) > 1 for n in lines}
    if bad:
        return bad
    for ped in {r[1] for r in rows}:
        mine = sorted((r[0], n, r[2], r[3]) for n, r in enumerate(rows, 1) if r[1] == ped)
        for a, b in zip(mine, mine[1:]):
            if math.hypot(b[2] - a[2], b[3] - a[3]) / ((b[0] - a[0]) * frame_seconds) > recorded.MAX_SPEED:
                bad |= {a[1], b[1]}
    return bad


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=_recordings())
def test_random_recordings_load_cleanly_or_name_file_and_line(tmp_path, rows):
    f = tmp_path / "rec.txt"
    f.write_text("".join(f"{r[0]!r}\t{r[1]!r}\t{r[2]!r}\t{r[3]!r}\n" for r in rows))
    bad = _bad_lines(rows, 0.04)
    try:
        out = recorded.read_ethucy(f, 0.04)
    except recorded.RecordingError as exc:
        msg = str(exc)
        m = re.match(re.escape(str(f)) + r", lines? (\d+)(?: and (\d+))?: ", msg)
        assert m, msg
        named = {int(g) for g in m.groups() if g}
        assert bad and named <= bad, (msg, bad)
        return
    assert not bad
    got = sorted(zip(out.frames, out.peds, out.xy[:, 0], out.xy[:, 1]))
    assert got == sorted(tuple(r) for r in rows)
    assert all(rows[n - 1][0] == fr for n, fr in zip(out.lines, out.frames))
