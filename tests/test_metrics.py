"""Metrics against trajectories computed by hand."""
import math

import numpy as np
import pytest
from shapely.geometry import Point

from reach import Occupancy
from safeplan import metrics
from safeplan.episode import Episode
from safeplan.episode_steps import HumanStep, Step
from safeplan.scenario import load_scenario


def straight(v=0.5, T=4.0, dt=0.5, y=0.0):
    """Robot along +x from (0, y) at speed v: times, states, controls."""
    t = np.arange(0, T + 1e-9, dt)
    states = np.column_stack([v * t, np.full_like(t, y), np.zeros_like(t), np.full_like(t, v)])
    controls = np.column_stack([np.full(len(t) - 1, v), np.zeros(len(t) - 1)])
    return t, states, controls


def still(p, t):
    return np.asarray(t, float), np.repeat(np.asarray(p, float)[None], len(t), axis=0)


def test_path_length_and_jerk_of_a_straight_line():
    t, s, u = straight()
    assert metrics.path_length(t, u) == pytest.approx(2.0)
    p = metrics.resampled_positions(t, s, u, 0.05)
    assert metrics.jerk(p, 0.05) == pytest.approx(0.0, abs=1e-9)


def test_jerk_of_a_cubic():
    h = 0.1
    tt = np.arange(0, 2, h)
    p = np.column_stack([tt ** 3, 2 * tt ** 3])
    assert metrics.jerk(p, h) == pytest.approx(6 * math.sqrt(5))


def test_min_distance_and_time_within_against_a_standing_person():
    t, s, u = straight()
    ht, hp = still((1.0, 0.5), [0.0, 4.0])
    d, when = metrics.min_distance(t, s, u, ht, hp)
    assert d == pytest.approx(0.5) and when == pytest.approx(2.0)
    # |x - 1| <= sqrt(0.6^2 - 0.5^2) at 0.5 m/s
    expected = 2 * math.sqrt(0.6 ** 2 - 0.5 ** 2) / 0.5
    assert metrics.time_within(t, s, u, ht, hp, 0.6) == pytest.approx(expected)
    assert metrics.time_within(t, s, u, ht, hp, 0.4) == 0.0
    first = metrics.first_time_within(t, s, u, ht, hp, 0.6)
    assert first == pytest.approx(2.0 - math.sqrt(0.11) / 0.5)


def test_collision_between_samples_is_found():
    # robot from (-1, 0) to (1, 0) and person from (0, -1) to (0, 1), both in one 1-s step: at the samples they are
    # sqrt(2) and 1.41 m apart, but at t = 0.5 they are at the same point
    t = np.array([0.0, 1.0])
    s = np.array([[-1.0, 0.0, 0.0, 2.0], [1.0, 0.0, 0.0, 2.0]])
    u = np.array([[2.0, 0.0]])
    ht, hp = np.array([0.0, 1.0]), np.array([[0.0, -1.0], [0.0, 1.0]])
    d, when = metrics.min_distance(t, s, u, ht, hp)
    assert d == pytest.approx(0.0, abs=1e-12) and when == pytest.approx(0.5)
    hit = metrics.first_time_within(t, s, u, ht, hp, 0.4)
    # |(-1 + 2t, 1 - 2t)| = 0.4  ->  t = 0.5 - 0.4 / (2 sqrt 2)
    assert hit == pytest.approx(0.5 - 0.4 / (2 * math.sqrt(2)))


def test_arc_positions_are_exact_and_the_sagitta_bound_is_tiny():
    # a full circle of radius 1 around (0, 1): v = 0.5, omega = 0.5, one control per second
    n = 13
    t = np.arange(n, dtype=float)
    u = np.tile([0.5, 0.5], (n - 1, 1))
    th = 0.5 * t
    s = np.column_stack([np.sin(th), 1 - np.cos(th), th, np.full(n, 0.5)])
    q = np.linspace(0, n - 1, 97)
    p = metrics.robot_positions_at(t, s, u, q)
    assert np.allclose(np.hypot(p[:, 0], p[:, 1] - 1.0), 1.0)
    ht, hp = still((0.0, 1.0), [0.0, n - 1.0])
    d, _ = metrics.min_distance(t, s, u, ht, hp)
    # chords of a unit circle over 0.5 rad: distance cos(0.25) minus the sagitta 1 - cos(0.25)
    assert d == pytest.approx(math.cos(0.25) - (1 - math.cos(0.25)), abs=1e-9)
    assert metrics.path_length(t, u) == pytest.approx(0.5 * (n - 1))


def test_goal_time():
    t, s, u = straight()
    # (the tolerance is widened by metrics.GOAL_SLACK = 1 mm: 2 ms at 0.5 m/s)
    assert metrics.goal_time(t, s, u, (2.0, 0.0), 0.3) == pytest.approx((1.7 - metrics.GOAL_SLACK) / 0.5)
    assert metrics.goal_time(t, s, u, (2.0, 1.0), 0.3) is None


def make_episode(occupancies, robot_y=0.0, human_xy=(1.0, 0.5), T=4.0):
    sc = load_scenario("misspecified_goal").to_dict()
    sc["predictor"]["r0"] = 0.1          # the full-FRS disks below start at 0.1 m
    t, s, u = straight(T=T, y=robot_y)
    ht = np.array([0.0, T + 2.0])
    hp = np.array([[human_xy, human_xy]])
    steps = [Step(0.0, s[0].tolist(), [HumanStep([0.0, 0.0], [0.5, 0.5], occ, 0.2, {})],
                  {"status": "ok", "states": s.tolist()}, 0.1) for occ in occupancies]
    return Episode(scenario=sc, predictor="test", planner="test", seed=0, times=t, states=s, controls=u,
                   human_names=["p"], human_radii=np.array([0.2]), human_times=ht, human_positions=hp,
                   human_active=np.ones((1, 2), bool), steps=steps,
                   outcome={"end_reason": "timeout", "end_time": T})


def test_episode_metrics_by_hand_values():
    times = np.array([0.0, 0.5, 1.0, 1.5])
    frs = Occupancy.from_disks(times, np.zeros((4, 2)), 0.1 + 0.6 * times)
    away = Occupancy(times, [Point(5, 5).buffer(0.3)] * 4)
    ep = make_episode([frs, away])
    m = metrics.compute_metrics(ep)
    assert m["collision"] is False and m["min_distance"] == pytest.approx(0.5)
    assert m["min_clearance"] == pytest.approx(0.1)
    assert m["reached_goal"] is False and m["success"] is False and m["time_to_goal"] is None
    assert m["path_length"] == pytest.approx(2.0)
    assert m["time_in_personal_space"] == pytest.approx(2 * math.sqrt(0.8 ** 2 - 0.5 ** 2) / 0.5)
    # coverage: the person at (1, 0.5) is 1.118 m from the origin, outside every disk of radius 0.1 + 0.6 tau
    # (at most 1.0 m); the far set never holds it either
    assert m["coverage"] == 0.0
    assert m["planning_time_mean"] == pytest.approx(0.1) and m["prediction_time_max"] == pytest.approx(0.2)
    assert m["step_time_mean"] == pytest.approx(0.3)
    # conservativeness: the disks are the full FRS itself (ratio 1, polygonised), the far set is small
    rows = metrics.coverage_pairs(ep)
    assert len(rows) == 6
    ratio_frs = sum(r[4] for r in rows[:3]) / sum(r[5] for r in rows[:3])
    assert ratio_frs == pytest.approx(1.0, rel=2e-3)
    far = 3 * Point(0, 0).buffer(0.3, quad_segs=16).area
    expected = (sum(r[4] for r in rows[:3]) + far) / sum(r[5] for r in rows)
    assert m["conservativeness"] == pytest.approx(expected, rel=1e-3)


def test_coverage_counts_inside_points():
    times = np.array([0.0, 1.0, 2.0])
    around = Occupancy(times, [Point(1.0, 0.5).buffer(0.2)] * 3)
    ep = make_episode([around])
    assert metrics.coverage(ep) == 1.0


def test_collision_and_success():
    times = np.array([0.0, 1.0])
    occ = Occupancy(times, [Point(9, 9).buffer(0.1)] * 2)
    hit = make_episode([occ], human_xy=(1.0, 0.3))      # passes at 0.3 m < 0.4 m
    m = metrics.compute_metrics(hit)
    assert m["collision"] is True and m["per_human"]["p"]["first_collision_time"] == pytest.approx(
        (1.0 - math.sqrt(0.4 ** 2 - 0.3 ** 2)) / 0.5, abs=1e-4)   # contact slack: 1 micrometre
    # a straight run reaching (-2, 0) +- 0.3 would be a success; here: the goal is behind the robot
    assert m["success"] is False


def test_tables_render():
    row = {"label": "a", "success": True, "time_to_goal": 9.123, "min_distance": None}
    text = metrics.format_table([row])
    assert "| a" in text and "yes" in text and "9.12" in text and "-" in text
    assert "time_to_goal (s)" in metrics.transpose_table([row], ["a"])


# -- an episode that ends at its first logged time (issue 10, item 1) ---------------------------------------------

def test_a_log_of_one_time_is_scored_at_that_time():
    t, s, u = np.array([0.0]), np.array([[3.0, 0.0, math.pi, 0.0]]), np.zeros((0, 2))
    on, off = still((3.1, 0.0), [0.0, 1.0]), still((5.0, 0.0), [0.0, 1.0])
    assert metrics.first_time_within(t, s, u, *on, 0.4) == 0.0
    assert metrics.first_time_within(t, s, u, *off, 0.4) is None
    assert metrics.min_distance(t, s, u, *on) == (pytest.approx(0.1), 0.0)
    # a person not present at that time is neither near nor far
    absent = np.array([0.0, 0.0])
    assert metrics.first_time_within(t, s, u, *on, 0.4, human_active=absent) is None
    assert metrics.min_distance(t, s, u, *on, human_active=absent)[0] == math.inf
    # a robot starting on its goal has reached it at t = 0
    assert metrics.goal_time(t, s, u, (3.2, 0.0), 0.3) == 0.0


def test_a_contact_at_the_start_is_a_collision_in_every_metric(tmp_path):
    from safeplan.scenario import find_scenario
    from safeplan.simulate import simulate
    text = find_scenario("misspecified_goal").read_text()
    assert "start = [0.0, 0.0]" in text
    path = tmp_path / "on_the_robot.toml"
    path.write_text(text.replace("start = [0.0, 0.0]", "start = [3.0, 0.0]"))   # the person on the robot
    episode = simulate(path, predictor="frs", duration=1.0)
    assert episode.outcome["end_reason"] == "collision"
    assert episode.outcome["collisions"][0]["time"] == 0.0
    m = metrics.compute_metrics(episode)
    assert m["collision"] is True and m["success"] is False
    assert m["per_human"]["walker"]["first_collision_time"] == 0.0
    # robot and person both at (3, 0), radii 0.2 each
    assert m["min_distance"] == pytest.approx(0.0, abs=1e-9)
    assert m["min_clearance"] == pytest.approx(-0.4, abs=1e-9)
