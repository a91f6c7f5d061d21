"""The command line end to end, in temporary folders."""
import json
import subprocess
import sys

import pytest

from safeplan.cli import MANIFEST, main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_help_is_there_for_a_newcomer(capsys):
    for argv in ([], ["run", "--help"], ["compare", "--help"], ["demo", "--help"]):
        with pytest.raises(SystemExit) if argv else _nothing():
            main(argv)
        out = capsys.readouterr().out
        assert "usage" in out.lower() or "COMMAND" in out
    main([])
    assert "demo" in capsys.readouterr().out


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False


def test_python_dash_m(tmp_path):
    r = subprocess.run([sys.executable, "-m", "safeplan", "run", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "--predictor" in r.stdout and "examples" in r.stdout


def test_run_writes_table_figures_and_log(tmp_path, capsys):
    out = tmp_path / "res"
    code, stdout, err = run(capsys, "run", "misspecified_goal", "--predictor", "frs", "--planner", "spline",
                            "--duration", "1.5", "--seed", "2", "--out", str(out), "--no-progress", "--animate")
    assert code == 0, err
    assert "frs + spline" in stdout and "min_distance" in stdout
    for f in ("metrics.json", "metrics.md", "episode.json", "trajectory.png", "predictions.png", "animation.gif"):
        assert (out / f).stat().st_size > 0, f
    m = json.loads((out / "metrics.json").read_text())
    assert m["predictor"] == "frs" and m["planner"] == "spline" and m["seed"] == 2 and m["steps"] == 3
    from safeplan import Episode
    assert Episode.load(out / "episode.json").seed == 2
    # running again overwrites only safeplan's own, unchanged files ...
    code, _, err = run(capsys, "run", "misspecified_goal", "--predictor", "frs", "--duration", "1",
                       "--out", str(out), "--no-progress")
    assert code == 0, err
    # ... but never a file the user changed (or wrote), unless --force
    (out / "metrics.md").write_text("my notes")
    (out / "keep.txt").write_text("mine")
    code, _, err = run(capsys, "run", "misspecified_goal", "--predictor", "frs", "--duration", "1",
                       "--out", str(out), "--no-progress")
    assert code == 2 and "refusing to overwrite" in err and "metrics.md" in err
    assert (out / "metrics.md").read_text() == "my notes"
    code, _, err = run(capsys, "run", "misspecified_goal", "--predictor", "frs", "--duration", "1",
                       "--out", str(out), "--no-progress", "--force")
    assert code == 0 and (out / "metrics.md").read_text() != "my notes"
    assert (out / "keep.txt").read_text() == "mine" and (out / MANIFEST).is_file()


def test_run_json_prints_one_object(tmp_path, capsys):
    code, stdout, err = run(capsys, "run", "two_goals", "--predictor", "frs", "--duration", "1",
                            "--out", str(tmp_path / "j"), "--json", "--format", "npz")
    assert code == 0, err
    m = json.loads(stdout)
    assert m["scenario"] == "two_goals" and "time_to_goal" in m and "coverage" in m
    assert (tmp_path / "j" / "episode.npz").is_file()


def test_compare_prints_one_table(tmp_path, capsys):
    code, stdout, err = run(capsys, "compare", "misspecified_goal", "--predictors", "frs", "bayes",
                            "--planners", "spline", "--duration", "1", "--out", str(tmp_path / "c"), "--no-progress")
    assert code == 0, err
    assert "frs + spline" in stdout and "bayes + spline" in stdout
    assert (tmp_path / "c" / "compare.json").is_file() and (tmp_path / "c" / "comparison_spline.png").is_file()
    code, stdout, _ = run(capsys, "compare", "misspecified_goal", "--predictors", "frs", "--planners", "spline",
                          "--duration", "1", "--json", "--no-progress")
    assert json.loads(stdout)["rows"][0]["label"] == "frs + spline"


def test_demo_quick(tmp_path, capsys):
    code, stdout, err = run(capsys, "demo", "--out", str(tmp_path / "d"), "--duration", "1", "--no-progress",
                            "--no-animate")
    assert code == 0, err
    for f in ("metrics.md", "metrics.json", "trajectory.png", "comparison.png", "predictions.png", "episode.json"):
        assert (tmp_path / "d" / f).is_file(), f
    assert "bafrs + nlp" in stdout and "What you are looking at" in stdout


def test_errors_are_one_line_with_exit_status(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[world]\nbounds = [0, 0, 1]\n")
    code, _, err = run(capsys, "run", str(bad), "--out", str(tmp_path / "x"))
    assert code == 2 and "bad.toml" in err and "world.bounds" in err
    code, out, err = run(capsys, "check", str(bad), "misspecified_goal")
    assert code == 1 and "misspecified_goal.toml: ok" in out
    code, out, _ = run(capsys, "list")
    assert code == 0 and "misspecified_goal" in out
