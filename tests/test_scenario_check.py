"""Scenario files that fail clearly: replayed recordings with bad rows, predictor and planner options that `run`
would refuse (caught by `check`), files that are not UTF-8, directories, and predictor.calibration."""
import textwrap

import pytest

from safeplan import NLPPlanner, ScenarioError, SplinePlanner, load_scenario
from safeplan.cli import main
from safeplan.scenario import check_scenario
from safeplan.simulate import build_planner, build_predictor
from scenario_text import MINIMAL


REPLAY = MINIMAL.replace('start = [0.0, 0.0]\n', "").replace(
    'kind = "goal"\ngoal = [2.0, 0.0]', 'kind = "replay"\nfile = "track.txt"\npedestrian = 7')

TRACK = ["100\t7.0\t0.0\t0.5", "110\t7.0\t0.1\t0.5", "120\t7.0\t0.2\t0.5", "130\t7.0\t0.3\t0.5"]


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def check_error(path) -> str:
    with pytest.raises(ScenarioError) as exc:
        check_scenario(path)
    msg = str(exc.value)
    assert str(path) in msg, msg
    return msg


# -- item 13: a replayed person's file is checked row by row ------------------------------------------------------

@pytest.mark.parametrize("row, problem", [("120\t7.0\tnan\t0.5", "line 3: x is not a finite number"),
                                          ("120\t7.0\t0.2\tinf", "line 3: y is not a finite number"),
                                          ("110\t7.0\t0.1\t0.5", "lines 2 and 3: pedestrian 7 appears twice"),
                                          ("120\t7.0\t1e9\t0.5", "lines 2 and 3: pedestrian 7 moves 1e+09 m")])
def test_bad_replay_rows_name_scenario_key_file_and_line(tmp_path, row, problem):
    rows = list(TRACK)
    rows[2] = row
    (tmp_path / "track.txt").write_text("\n".join(rows))
    p = write(tmp_path, REPLAY)
    with pytest.raises(ScenarioError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert str(p) in msg and "humans[0].behaviour.file" in msg and str(tmp_path / "track.txt") in msg, msg
    assert problem in msg, msg


def test_empty_or_missing_replay_file(tmp_path):
    (tmp_path / "track.txt").write_text("")
    p = write(tmp_path, REPLAY)
    with pytest.raises(ScenarioError, match=r"humans\[0\]\.behaviour\.file: .*track\.txt, line 1: the file holds no"):
        load_scenario(p)
    (tmp_path / "track.txt").unlink()
    with pytest.raises(ScenarioError, match=r"humans\[0\]\.behaviour\.file: .*track\.txt: no such file"):
        load_scenario(p)


def test_inline_track_jump_is_refused(tmp_path):
    text = MINIMAL.replace('start = [0.0, 0.0]\n', "").replace(
        'kind = "goal"\ngoal = [2.0, 0.0]', 'kind = "replay"\ntimes = [0.0, 0.4, 0.8]\n'
                                           'positions = [[0.0, 0.0], [0.1, 0.0], [1e9, 0.0]]')
    with pytest.raises(ScenarioError, match=r"humans\[0\]\.behaviour\.positions: positions\[1\] to positions\[2\] "
                                            r"is 2\.5e\+09 m/s, faster than the plausible 10 m/s"):
        load_scenario(write(tmp_path, text))


def test_clean_replay_file_loads(tmp_path):
    (tmp_path / "track.txt").write_text("\n".join(TRACK))
    sc = check_scenario(write(tmp_path, REPLAY))
    assert sc.humans[0].behaviour.track_times == pytest.approx((0.0, 0.4, 0.8, 1.2))
    assert sc.humans[0].start == (0.0, 0.5)


# -- item 14: check builds the predictors and planners run would build -------------------------------------------

@pytest.mark.parametrize("table, line, key, words", [
    ("predictor.bafrs", "delta = -0.1", "predictor.bafrs.delta", "non-negative"),
    ("predictor.bafrs", "cell = 0", "predictor.bafrs.cell", "positive"),
    ("predictor.bafrs", "belief_cells = 1", "predictor.bafrs.belief_cells", "at least 5"),
    ("predictor.bafrs", "belief_cell = 21", "predictor.bafrs.belief_cell", "did you mean 'belief_cells'"),
    ("predictor.bayes", "mass = 2", "predictor.bayes.mass", "strictly between 0 and 1"),
    ("predictor.frs", "cell = 'fine'", "predictor.frs.cell", "must be a number"),
    ("planner.nlp", "n_control_points = 2", "planner.nlp.n_control_points", "at least 5"),
    ("planner.spline", "w_gaol = 1.0", "planner.spline.w_gaol", "did you mean 'w_goal'"),
])
def test_check_refuses_options_that_run_refuses(tmp_path, capsys, table, line, key, words):
    p = write(tmp_path, MINIMAL + f"\n[{table}]\n{line}\n")
    sc = load_scenario(p)            # the file's own keys are fine ...
    kind = table.split(".")[1]
    with pytest.raises((ValueError, TypeError)):   # ... but building what run builds fails
        if table.startswith("predictor"):
            build_predictor(sc.predictor, sc.humans[0].model.build(), kind)
        else:
            build_planner(sc, kind)
    msg = check_error(p)
    assert f"{key}:" in msg and words in msg, msg
    assert main(["check", str(p)]) == 1
    out, err = capsys.readouterr()
    assert "ok" not in out and key in err


def test_check_names_scenario_keys_the_options_clash_with(tmp_path):
    msg = check_error(write(tmp_path, MINIMAL + "\n[predictor]\nr0 = 0.05\n"))
    assert "predictor.r0:" in msg and "half the diagonal" in msg


def test_check_refuses_a_planner_horizon_too_short_for_the_nlp_planner(tmp_path):
    # 0.25 s is 5 steps of 0.05 s, but the NLP planner needs 5 control points; the file reader refuses it
    # already (so `run` does too), naming the key
    with pytest.raises(ValueError):
        NLPPlanner(horizon=0.25, dt=0.05)
    p = write(tmp_path, MINIMAL + "\n[planner]\nhorizon = 0.25\ndt = 0.05\nreplan = 0.25\n")
    with pytest.raises(ScenarioError, match="planner.horizon: .*0.25"):
        load_scenario(p)
    msg = check_error(p)
    assert "planner.horizon:" in msg and "n_control_points" in msg


def test_check_refuses_a_planner_horizon_that_is_not_a_multiple_of_dt(tmp_path):
    with pytest.raises(ValueError):
        SplinePlanner(horizon=1.05, dt=0.1)
    p = write(tmp_path, MINIMAL + "\n[planner]\nhorizon = 1.05\ndt = 0.1\n")
    with pytest.raises(ScenarioError, match="planner.horizon: .*1.05"):
        load_scenario(p)
    msg = check_error(p)
    assert "planner.horizon:" in msg and "multiple" in msg


def test_defaults_pass_check_and_build(tmp_path, capsys):
    p = write(tmp_path, MINIMAL)
    sc = check_scenario(p)
    for kind in ("bafrs", "bayes", "frs"):
        assert build_predictor(sc.predictor, sc.humans[0].model.build(), kind) is not None
    assert main(["check", str(p), "misspecified_goal"]) == 0
    assert capsys.readouterr().out.count(": ok (") == 2


# -- item 15 and predictor.calibration --------------------------------------------------------------------------

def test_invalid_utf8_names_file_and_line(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes(b'description = "caf\xe9"\n' + MINIMAL.encode())
    with pytest.raises(ScenarioError, match=r"latin1\.toml: line 1: not valid UTF-8"):
        load_scenario(p)
    p.write_bytes(MINIMAL.encode() + b'name = "caf\xe9"\n')      # MINIMAL ends its 14th line
    with pytest.raises(ScenarioError, match=r"latin1\.toml: line 15: not valid UTF-8"):
        load_scenario(p)


def test_a_directory_is_not_a_scenario(tmp_path):
    with pytest.raises(ScenarioError, match="is a directory, not a scenario file"):
        load_scenario(tmp_path)


def test_calibration_path_is_resolved_and_checked(tmp_path):
    (tmp_path / "cal").mkdir()
    (tmp_path / "cal" / "c.toml").write_text("x = 1\n")
    sc = load_scenario(write(tmp_path, MINIMAL + '\n[predictor]\ncalibration = "cal/c.toml"\n'))
    assert sc.predictor.calibration == str((tmp_path / "cal" / "c.toml").resolve())
    assert load_scenario(write(tmp_path, MINIMAL)).predictor.calibration is None
    again = load_scenario(write(tmp_path, MINIMAL)).to_dict()
    assert "calibration" not in again["predictor"]
    from safeplan.scenario import scenario_from_dict
    assert scenario_from_dict(sc.to_dict()).predictor.calibration == sc.predictor.calibration
    for bad, words in (("cal/missing.toml", "no such file"), ("cal", "is a directory")):
        with pytest.raises(ScenarioError, match=rf"predictor\.calibration: .*{words}"):
            load_scenario(write(tmp_path, MINIMAL + f'\n[predictor]\ncalibration = "{bad}"\n'))
    with pytest.raises(ScenarioError, match=r"predictor\.calibration: must be a string"):
        load_scenario(write(tmp_path, MINIMAL + "\n[predictor]\ncalibration = 3\n"))
