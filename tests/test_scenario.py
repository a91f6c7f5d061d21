"""Scenario files: every shipped one loads; every kind of mistake names the file, the key and the problem."""
import math
import textwrap

import numpy as np
import pytest

from safeplan import ScenarioError, list_scenarios, load_scenario
from safeplan.scenario import SCENARIO_DIR, Scenario, find_scenario, scenario_from_dict
from scenario_text import MINIMAL



def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def error_of(tmp_path, text, name="s.toml") -> str:
    p = write(tmp_path, text, name)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert str(p) in msg, msg  # every message names the file
    return msg


def test_shipped_scenarios_load():
    names = list_scenarios()
    for required in ("misspecified_goal", "two_goals", "irrational", "crossing", "eth_replay"):
        assert required in names
    for n in names:
        sc = load_scenario(n)
        assert isinstance(sc, Scenario) and sc.humans and sc.description


def test_paper_scenario_is_the_papers_case():
    sc = load_scenario("misspecified_goal")
    assert sc.robot.start[:2] == (3.0, 0.0) and math.isclose(sc.robot.start[2], math.pi)
    assert sc.robot.goal == (-2.0, 0.0) and sc.robot.goal_tolerance == 0.3
    (h,) = sc.humans
    assert h.start == (0.0, 0.0) and h.behaviour.goal == (2.0, 0.0)
    assert h.model.goals == ((2.0, 2.0), (2.0, -2.0)) and h.model.prior == (0.5, 0.5)
    assert h.modelled_goal is False  # the true goal is one the model does not know
    assert load_scenario("two_goals").humans[0].modelled_goal is True


def test_minimal_file_gets_defaults(tmp_path):
    sc = load_scenario(write(tmp_path, MINIMAL))
    assert sc.name == "s" and sc.predictor.kind == "bafrs" and sc.planner.kind == "nlp"
    assert sc.humans[0].model.prior == (0.5, 0.5) and sc.humans[0].model.speed == sc.humans[0].speed
    assert sc.run.duration > 0 and sc.robot.radius == 0.2


def test_round_trip_through_dict(tmp_path):
    for n in list_scenarios():
        sc = load_scenario(n)
        again = scenario_from_dict(sc.to_dict())
        assert again.to_dict() == sc.to_dict()


def test_with_options():
    sc = load_scenario("misspecified_goal")
    other = sc.with_options(predictor="bayes", planner="spline", seed=4, duration=2.0)
    assert (other.predictor.kind, other.planner.kind, other.run.seed, other.run.duration) == ("bayes", "spline", 4, 2.0)
    assert sc.predictor.kind == "bafrs"  # unchanged
    with pytest.raises(ScenarioError, match="predictor.kind"):
        sc.with_options(predictor="oracle")
    with pytest.raises(ScenarioError, match="run.seed"):
        sc.with_options(seed=-1)


def test_unknown_key_suggests_the_right_one(tmp_path):
    msg = error_of(tmp_path, MINIMAL.replace("goal = [-2.0, 0.0]", "goal = [-2.0, 0.0]\ngoal_tolerence = 0.2"))
    assert "robot.goal_tolerence" in msg and "unknown key" in msg and "goal_tolerance" in msg


def test_unknown_top_level_table(tmp_path):
    msg = error_of(tmp_path, MINIMAL + "\n[planer]\nkind = 'nlp'\n")
    assert "planer" in msg and "planner" in msg


def test_missing_field(tmp_path):
    msg = error_of(tmp_path, MINIMAL.replace("goal = [-2.0, 0.0]\n", ""))
    assert "robot.goal" in msg and "missing" in msg
    msg = error_of(tmp_path, MINIMAL.replace('kind = "goal_directed"\n', ""))
    assert "humans[0].model.kind" in msg and "missing" in msg


def test_wrong_type(tmp_path):
    msg = error_of(tmp_path, MINIMAL.replace("start = [2.0, 0.0, 3.14]", 'start = "east"'))
    assert "robot.start" in msg and "3 finite numbers" in msg
    msg = error_of(tmp_path, MINIMAL + "\n[run]\nseed = 1.5\n")
    assert "run.seed" in msg and "integer" in msg


def test_invalid_polygon(tmp_path):
    bowtie = MINIMAL.replace("bounds = [-3, -3, 3, 3]", "bounds = [-3, -3, 3, 3]\n[[world.obstacles]]\n"
                             "polygon = [[0, 1], [1, 2], [1, 1], [0, 2]]")
    msg = error_of(tmp_path, bowtie)
    assert "world.obstacles[0].polygon" in msg and "not a valid polygon" in msg and "Self-intersection" in msg
    msg = error_of(tmp_path, MINIMAL.replace("bounds = [-3, -3, 3, 3]", "bounds = [-3, -3, 3, 3]\n"
                                             "[[world.obstacles]]\npolygon = [[0, 1], [1, 2]]"))
    assert "at least 3 corners" in msg


def test_start_inside_obstacle(tmp_path):
    text = MINIMAL.replace("bounds = [-3, -3, 3, 3]", "bounds = [-3, -3, 3, 3]\n[[world.obstacles]]\n"
                           'name = "table"\nbox = [1.5, -0.5, 2.5, 0.5]')
    msg = error_of(tmp_path, text)
    assert "robot.start" in msg and "inside obstacle 'table'" in msg and "world.obstacles[0]" in msg
    # a start outside the obstacle but closer than the robot radius is also refused
    text = MINIMAL.replace("bounds = [-3, -3, 3, 3]", "bounds = [-3, -3, 3, 3]\n[[world.obstacles]]\n"
                           "box = [2.1, -0.5, 2.5, 0.5]")
    assert "closer than the radius" in error_of(tmp_path, text)


def test_human_start_and_goal_outside_bounds(tmp_path):
    msg = error_of(tmp_path, MINIMAL.replace("start = [0.0, 0.0]", "start = [9.0, 0.0]"))
    assert "humans[0].start" in msg and "outside the world bounds" in msg


def test_bad_prior_and_kinds(tmp_path):
    msg = error_of(tmp_path, MINIMAL.replace("goals = [[2.0, 2.0], [2.0, -2.0]]",
                                             "goals = [[2.0, 2.0], [2.0, -2.0]]\nprior = [0.7, 0.7]"))
    assert "humans[0].model.prior" in msg and "summing to one" in msg
    msg = error_of(tmp_path, MINIMAL.replace('kind = "goal"', 'kind = "teleport"'))
    assert "humans[0].behaviour.kind" in msg and "teleport" in msg
    msg = error_of(tmp_path, MINIMAL + "\n[predictor]\nkind = 'oracle'\n")
    assert "predictor.kind" in msg


def test_per_planner_prediction_horizon(tmp_path):
    sc = load_scenario(write(tmp_path, MINIMAL + "\n[predictor]\nhorizon = {nlp = 3.0, spline = 1.5}\n"))
    assert sc.predictor.horizon_for("nlp") == 3.0 and sc.predictor.horizon_for("spline") == 1.5
    assert sc.predictor.horizon == 3.0 and sc.predictor.times(0.0, 1.5)[-1] == 1.5
    msg = error_of(tmp_path, MINIMAL + "\n[predictor]\nhorizon = {rrt = 3.0}\n")
    assert "predictor.horizon" in msg and "rrt" in msg


def test_predictor_options_may_not_repeat_scenario_settings(tmp_path):
    msg = error_of(tmp_path, MINIMAL + "\n[predictor]\nkind = 'bafrs'\n[predictor.bafrs]\nr0 = 0.3\n")
    assert "predictor.bafrs.r0" in msg


def test_toml_syntax_error(tmp_path):
    msg = error_of(tmp_path, MINIMAL + "\n[run\nduration = 3\n")
    assert "not valid TOML" in msg


def test_missing_file_lists_shipped_ones():
    with pytest.raises(ScenarioError, match="misspecified_goal"):
        find_scenario("no_such_scenario")


def test_replay_time_steps(tmp_path):
    # biwi_eth: 10 frame ids are 0.667 s; other ETH/UCY files: 0.4 s (the default from the file name)
    rows = "\n".join(f"{f}\t7.0\t{0.1 * k:.2f}\t0.5" for k, f in enumerate(range(100, 200, 10)))
    (tmp_path / "biwi_eth_x.txt").write_text(rows)
    (tmp_path / "zara_x.txt").write_text(rows)
    replay = MINIMAL.replace('start = [0.0, 0.0]\n', "").replace(
        'kind = "goal"\ngoal = [2.0, 0.0]', 'kind = "replay"\nfile = "{f}"\npedestrian = 7')
    eth = load_scenario(write(tmp_path, replay.replace("{f}", "biwi_eth_x.txt"), "a.toml"))
    zara = load_scenario(write(tmp_path, replay.replace("{f}", "zara_x.txt"), "b.toml"))
    assert np.allclose(np.diff(eth.humans[0].behaviour.track_times), 10 / 15)
    assert np.allclose(np.diff(zara.humans[0].behaviour.track_times), 0.4)
    assert eth.humans[0].start == (0.0, 0.5)
    msg = error_of(tmp_path, replay.replace("{f}", "zara_x.txt").replace("pedestrian = 7", "pedestrian = 8"), "c.toml")
    assert "humans[0].behaviour.pedestrian" in msg and "ids there: 7" in msg


def test_shipped_replay_uses_the_eth_step():
    sc = load_scenario("eth_replay")
    steps = np.diff(sc.humans[2].behaviour.track_times)
    assert np.allclose(steps, 10 / 15)


def test_shipped_excerpt_is_the_stated_rows_of_the_shipped_recording():
    # scenarios/data/README.md: the rows of biwi_eth.txt with frame ids 1550 to 1950, copied unchanged
    from safeplan.recorded import ethucy_dir

    def rows(path):
        return [line.split() for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    excerpt = rows(SCENARIO_DIR / "data" / "biwi_eth_excerpt.txt")
    full = [r for r in rows(ethucy_dir() / "biwi_eth.txt") if 1550 <= float(r[0]) <= 1950]
    assert len(excerpt) == 81 and excerpt == full
    ids = {int(float(r[1])) for r in excerpt}
    assert min(ids) == 28 and max(ids) == 38          # "pedestrians 28 to 38"
