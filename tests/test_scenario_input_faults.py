"""Two input faults refused when the scenario file is read (so `safeplan run` refuses them, not only `safeplan
check`): a TOML boolean where an option takes a number, and a planner horizon that is not a whole multiple of dt
or is too short for the NLP planner. Each error names the file, the key and the value."""
import pytest
from scenario_text import MINIMAL

from safeplan import ScenarioError, load_scenario
from safeplan.cli import main as cli_main
from safeplan.planners.nlp import MIN_HORIZON, default_control_points


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def load_error(path) -> str:
    with pytest.raises(ScenarioError) as exc:
        load_scenario(path)
    return str(exc.value)


@pytest.mark.parametrize("table, key, value", [
    ("predictor.bafrs", "delta", "false"),
    ("predictor.bafrs", "delta", "true"),
    ("predictor.bafrs", "containment_margin", "false"),   # an option of the BA-FRS symmetry cache
    ("predictor.bayes", "cell", "true"),
    ("planner.nlp", "penalty", "false"),
    ("planner.nlp", "n_control_points", "true"),           # default None, annotated as a number
    ("planner.spline", "grid_size", "true"),
])
def test_a_boolean_is_not_a_number_anywhere(tmp_path, table, key, value):
    path = write(tmp_path, MINIMAL + f"\n[{table}]\n{key} = {value}\n")
    msg = load_error(path)
    assert str(path) in msg and f"{table}.{key}" in msg and f"bool {value.capitalize()}" in msg, msg


def test_a_boolean_option_still_takes_a_boolean(tmp_path):
    sc = load_scenario(write(tmp_path, MINIMAL + "\n[predictor.bafrs]\ncache = false\n[planner.nlp]\n"
                                                 "warm_start = false\nevasive = true\n"))
    assert sc.predictor.kwargs("bafrs")["cache"] is False
    assert sc.planner.kwargs("nlp") == {"warm_start": False, "evasive": True}


def test_run_refuses_a_boolean_delta_before_it_starts(tmp_path, capsys):
    path = write(tmp_path, MINIMAL + "\n[predictor.bafrs]\ndelta = false\n")
    code = cli_main(["run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code != 0 and f"{path}: predictor.bafrs.delta" in err and "bool False" in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("horizon, dt", [(2.95, 0.1), (1.0, 0.3), (0.25, 0.1)])
def test_a_horizon_that_is_not_a_multiple_of_dt_is_refused(tmp_path, horizon, dt):
    path = write(tmp_path, MINIMAL + f"\n[planner]\nhorizon = {horizon}\ndt = {dt}\nreplan = 0.1\n")
    msg = load_error(path)
    assert f"{path}: planner.horizon" in msg and repr(horizon) in msg and "multiple" in msg, msg


@pytest.mark.parametrize("horizon", [0.2, 0.3, 0.4])
def test_a_horizon_too_short_for_the_nlp_is_refused(tmp_path, horizon):
    assert default_control_points(horizon) < 5     # the independent fact: fewer than 5 control points
    path = write(tmp_path, MINIMAL + f"\n[planner]\nhorizon = {horizon}\ndt = 0.1\nreplan = 0.1\n")
    msg = load_error(path)
    assert f"{path}: planner.horizon" in msg and repr(horizon) in msg and f"{MIN_HORIZON:g} s" in msg, msg


def test_the_shortest_accepted_horizon_builds_both_planners(tmp_path):
    from safeplan.factory import build_planner
    assert default_control_points(MIN_HORIZON) == 5
    sc = load_scenario(write(tmp_path, MINIMAL + f"\n[planner]\nhorizon = {MIN_HORIZON}\ndt = 0.05\n"
                                                 "replan = 0.1\n"))
    for kind in ("nlp", "spline"):
        assert build_planner(sc, kind).horizon == pytest.approx(MIN_HORIZON)


def test_a_short_horizon_is_accepted_with_explicit_control_points(tmp_path):
    sc = load_scenario(write(tmp_path, MINIMAL + "\n[planner]\nhorizon = 0.4\ndt = 0.1\nreplan = 0.1\n"
                                                 "[planner.nlp]\nn_control_points = 5\n"))
    assert sc.planner.horizon == 0.4


def test_a_planner_tables_own_horizon_is_checked_too(tmp_path):
    path = write(tmp_path, MINIMAL + "\n[planner.spline]\nhorizon = 2.55\n")
    msg = load_error(path)
    assert f"{path}: planner.spline.horizon" in msg and "2.55" in msg and "planner.dt = 0.1 s" in msg, msg
    path = write(tmp_path, MINIMAL + "\n[planner.nlp]\ndt = 0.07\n", "t.toml")
    msg = load_error(path)
    assert f"{path}: planner.nlp.dt" in msg and "planner.nlp.dt = 0.07 s" in msg, msg


def test_only_the_nlp_needs_the_longer_horizon(tmp_path):
    # the spline planner's own short horizon is fine; the NLP's own horizon replaces planner.horizon for it
    sc = load_scenario(write(tmp_path, MINIMAL + "\n[planner.spline]\nhorizon = 0.4\n"))
    assert sc.planner.kwargs("spline")["horizon"] == 0.4
    sc = load_scenario(write(tmp_path, MINIMAL + "\n[planner]\nhorizon = 0.4\nreplan = 0.2\n[planner.nlp]\n"
                                                 "horizon = 3.0\n", "t.toml"))
    assert sc.planner.horizon == 0.4
    path = write(tmp_path, MINIMAL + "\n[planner.nlp]\nhorizon = 0.3\n", "u.toml")
    assert f"{path}: planner.nlp.horizon" in load_error(path)
