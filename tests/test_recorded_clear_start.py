"""The clear-start check of the recorded windows (`safeplan.recorded.clear_start`): nobody of a window, as it is
replayed (recorded, or extended by the lead-in the window is chosen for), comes within `clear_start` of the
robot's start during the first second; the shipped sweeps with and without a lead-in share their windows."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from safeplan import recorded
from safeplan.recorded.clear_start import CLEAR_SECONDS, closest_to_start, early_segments, min_distance_from_point
from safeplan.recorded.ethucy import Recording, Track

LEAD_IN = 1.5
CLEAR = 1.0          # find_windows' default clear_start (m)


# -- a constructed recording: two people who walk into view through the start ----------------------------------

def _standing(pid, x, y, t_end=40.0, step=0.4):
    t = np.arange(0.0, t_end + 1e-9, step)
    return Track(pid, t, np.column_stack([np.full(len(t), x), np.full(len(t), y)]))


def _walker(pid, t_first, x_first, y, vx, t_end=40.0, step=0.4):
    t = np.arange(t_first, t_end + 1e-9, step)
    return Track(pid, t, np.column_stack([x_first + vx * (t - t_first), np.full(len(t), y)]))


def _scene():
    """Five people standing at the origin (the middle of the robot's path, which they meet), four far away at
    the corners (they fix the scene's extent), and two who first appear 1.2 s after t0 = 1 s and walk along the
    x axis: extended backward at their velocity (1 m/s), they pass 0.3 m from either end of the path (the two
    possible starts, (-3, 0) and (3, 0)) at 0.5 s after t0."""
    t0, t_first = 1.0, 2.2
    tracks = [_standing(f"c{k}", 0.0, 0.0) for k in range(5)]
    tracks += [_standing(f"k{k}", x, y) for k, (x, y) in enumerate([(-5, -5), (-5, 5), (5, -5), (5, 5)])]
    # at t0 + 0.5 s the extended walkers are at (-3, 0.3) and (3, -0.3)
    tracks += [_walker("w1", t_first, -3.0 + (t_first - t0 - 0.5), 0.3, 1.0),
               _walker("w2", t_first, 3.0 - (t_first - t0 - 0.5), -0.3, -1.0)]
    return Recording("constructed", "constructed.txt", 0.4, tuple(tracks), (-5.0, -5.0, 5.0, 5.0))


KW = {"windows": 1, "duration": 12.0, "path_length": 6.0, "n_angles": 1, "stride": 30.0}


def test_the_constructed_scene_has_a_window_as_recorded():
    found = recorded.find_windows(_scene(), **KW)
    assert len(found) == 1
    w = found[0]
    assert w["t0"] == 1.0 and {tuple(np.round(w["start"][:2], 9))} <= {(-3.0, 0.0), (3.0, 0.0)}
    assert w["met"] >= 5


def test_a_window_whose_extended_track_crosses_the_start_is_rejected():
    # independent truth: at t0 + 0.5 s the walker extended by 1.5 s is 0.3 m from the start, inside 1 m
    rec = _scene()
    w1 = next(tr for tr in rec.tracks if tr.pid == "w1")
    t_rel = 0.5
    x = w1.positions[0, 0] - (w1.times[0] - (1.0 + t_rel)) * 1.0
    assert math.hypot(x - (-3.0), 0.3) == pytest.approx(0.3)
    assert recorded.find_windows(rec, lead_in=LEAD_IN, **KW) == []
    # a lead-in too short to reach the first second (first sample at 1.2 s) keeps the window
    assert len(recorded.find_windows(rec, lead_in=0.1, **KW)) == 1


def test_min_distance_from_point_of_a_straight_walk_is_its_perpendicular_distance():
    t = np.array([0.0, 0.4, 0.8, 1.2])
    p = np.column_stack([-1.0 + t * 2.0, np.full(4, 0.7)])       # along y = 0.7 through x = 0 at t = 0.5
    assert min_distance_from_point((0.0, 0.0), t, p, 0.0, 1.0) == pytest.approx(0.7, abs=1e-12)
    # only [0, 0.25]: nearest at t = 0.25, x = -0.5
    assert min_distance_from_point((0.0, 0.0), t, p, 0.0, 0.25) == pytest.approx(math.hypot(0.5, 0.7), abs=1e-12)
    assert min_distance_from_point((0.0, 0.0), t, p, 1.5, 2.0) == math.inf
    assert min_distance_from_point((0.0, 0.0), t[:1], p[:1], 0.0, 1.0) == pytest.approx(math.hypot(1.0, 0.7))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), people=st.integers(0, 4))
def test_the_closest_person_is_the_least_distance_of_any_track(seed, people):
    """closest_to_start over a window's stacked segments equals the least `min_distance_from_point` over its
    tracks during [0, CLEAR_SECONDS], exactly (inf for nobody present)."""
    rng = np.random.default_rng(seed)
    samples = []
    for k in range(people):
        n = int(rng.integers(1, 7))
        t = np.cumsum(rng.uniform(0.05, 0.6, n)) + rng.uniform(-1.5, 1.2)
        samples.append((k, t, rng.uniform(-3, 3, (n, 2))))
    c = rng.uniform(-2, 2, 2)
    want = min((min_distance_from_point(c, t, p, 0.0, CLEAR_SECONDS) for _, t, p in samples), default=math.inf)
    assert closest_to_start(c, early_segments(samples)) == want


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 8), seed=st.integers(0, 10_000), t_lo=st.floats(-1.0, 1.0), span=st.floats(0.0, 2.0))
def test_min_distance_from_point_is_the_minimum_over_a_fine_time_grid(n, seed, t_lo, span):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.5, n)) - 0.5
    p = rng.uniform(-2, 2, (n, 2))
    c = rng.uniform(-2, 2, 2)
    t_hi = t_lo + span
    exact = min_distance_from_point(c, t, p, t_lo, t_hi)
    grid = np.linspace(max(t_lo, t[0]), min(t_hi, t[-1]), 20001)
    if grid[0] > grid[-1]:
        assert exact == math.inf
        return
    q = np.column_stack([np.interp(grid, t, p[:, 0]), np.interp(grid, t, p[:, 1])])
    sampled = float(np.min(np.hypot(*(q - c).T)))
    speed = float(np.max(np.hypot(*np.diff(p, axis=0).T) / np.diff(t))) if n > 1 else 0.0
    assert exact <= sampled + 1e-12
    assert sampled - exact <= speed * (grid[1] - grid[0] if len(grid) > 1 else 0.0) + 1e-9


def test_the_clear_for_lead_in_is_checked():
    for bad in (1.0, -1.0, float("nan"), 13.0, True):
        with pytest.raises(recorded.RecordingError, match=r"clear_for_lead_in: must be a number of seconds from "
                                                          r"the lead-in \(1.5 s\) to the duration \(12 s\), got"):
            recorded.window_scenarios(scenes=["biwi_hotel"], windows=1, lead_in=1.5, clear_for_lead_in=bad)


# -- the shipped sweeps -------------------------------------------------------------------------------------

PAIRS = [("recorded_loop_every_group", "recorded_loop_every_group_lead_in"),
         ("recorded_loop_every_group_refs", "recorded_loop_every_group_refs_lead_in"),
         ("recorded_loop_uncalibrated", "recorded_loop_uncalibrated_lead_in")]
SAME_AS_EVERY_GROUP = ["recorded_loop", "recorded_loop_refs"]


def _recorded_tables(name):
    import tomllib

    from safeplan.sweep import find_sweep
    return tomllib.loads(find_sweep(name).read_text())["recorded"]


@pytest.fixture(scope="module")
def shipped():
    """The two sweeps of the first pair, loaded (their windows); the others' [[recorded]] tables are checked to
    be the same tables (`test_the_as_recorded_and_lead_in_sweeps_run_the_same_windows`)."""
    from safeplan.sweep import find_sweep, load_sweep
    return {n: load_sweep(find_sweep(n)) for n in PAIRS[0]}


def _raw_tracks(scene):
    """Track id -> (times s, positions m) read straight from the shipped file (`frame ped x y`, 10 frame ids
    per step), one piece per id (the windows' people have no gaps)."""
    step = 10.0 / 15.0 if scene == "biwi_eth" else 0.4
    rows = np.loadtxt(recorded.ethucy_dir() / f"{scene}.txt", ndmin=2)
    out = {}
    for ped in np.unique(rows[:, 1]):
        r = rows[rows[:, 1] == ped]
        r = r[np.argsort(r[:, 0])]
        out[f"{ped:g}"] = (r[:, 0] / 10.0 * step, r[:, 2:4])
    return out, step


def _closest_to_start_from_files(src, lead_in, raw_cache):
    """The smallest distance from the robot's start over [0, 1] s of every person of a window, from the raw
    file: extended backward by `lead_in` at the velocity of the first to the third sample when the person's
    first sample falls after t0 - 1 s; on a 1 ms grid."""
    data = src.data
    scene = data["name"].split("@")[0]
    t0 = float(data["name"].split("@")[1].rstrip("s"))
    key_t0 = float(src.source.split("t0=")[1].split(",")[0])
    assert abs(t0 - key_t0) < 0.051
    if scene not in raw_cache:
        raw_cache[scene] = _raw_tracks(scene)
    raw, _ = raw_cache[scene]
    start = np.asarray(data["robot"]["start"][:2])
    grid = np.linspace(0.0, CLEAR_SECONDS, 1001)
    best = math.inf
    for h in data["humans"]:
        t, p = raw[h["name"][len("ped"):]]
        t = t - key_t0
        if lead_in > 0 and t[0] > -1.0 + 1e-9:
            v = (p[2] - p[0]) / (t[2] - t[0])
            t = np.concatenate([[t[0] - lead_in], t])
            p = np.vstack([p[0] - lead_in * v, p])
        on = (grid >= t[0]) & (grid <= t[-1])
        if on.any():
            q = np.column_stack([np.interp(grid[on], t, p[:, 0]), np.interp(grid[on], t, p[:, 1])])
            best = min(best, float(np.min(np.hypot(*(q - start).T))))
    return best


def test_nobody_passes_next_to_the_start_in_any_shipped_window(shipped):
    raw_cache = {}
    checked = 0
    for name, sweep in shipped.items():
        lead = 1.5 if name.endswith("_lead_in") else 0.0
        for label, src in sweep.scenarios.items():
            if not src.source.startswith("ethucy/"):
                continue
            d = _closest_to_start_from_files(src, lead, raw_cache)
            assert d >= CLEAR, f"{name} {label}: a person passes {d:.3f} m from the start in the first second"
            checked += 1
    assert checked == 20 * len(shipped)


def _window(src):
    return src.source.split(",model=")[0]


def test_the_as_recorded_and_lead_in_sweeps_run_the_same_windows(shipped):
    # every recorded_loop* sweep has the same [[recorded]] tables but for the lead-in, so the same windows
    reference = _recorded_tables(PAIRS[0][0])
    assert all(t["clear_for_lead_in"] == LEAD_IN and "lead_in" not in t for t in reference)
    for name in [n for pair in PAIRS for n in pair] + SAME_AS_EVERY_GROUP:
        tables = _recorded_tables(name)
        lead = [t.pop("lead_in", 0.0) for t in tables]
        assert set(lead) == ({LEAD_IN} if name.endswith("_lead_in") else {0.0}), name
        assert tables == reference, name
    # and the loaded windows agree: same labels but the lead-in's suffix, same window in the key
    plain, lead = (shipped[n].scenarios for n in PAIRS[0])
    assert [label + "+lead1.5s" for label in plain] == list(lead)
    for label, src in plain.items():
        other = lead[label + "+lead1.5s"]
        assert _window(src) == _window(other)
        assert other.source == src.source + ",lead_in=1.5"


def test_every_shipped_window_has_its_own_key(shipped):
    for sweep in shipped.values():
        keys = [src.source for src in sweep.scenarios.values()]
        assert len(set(keys)) == len(keys) == 20
        # the key names the window: its t0, start, goal and people
        assert len({k.split(",model=")[0] for k in keys}) == 20
