"""The command line end to end, in temporary folders."""
import json
import subprocess
import sys

import pytest

from pathlib import Path

from safeplan.cli import MANIFEST, main

ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_help_is_there_for_a_newcomer(capsys):
    import argparse

    from safeplan.cli import build_parser
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert {"demo", "run", "compare", "list", "check", "sweep"} <= set(sub.choices)
    for name, parser in sub.choices.items():
        # every option of every command says what it does, and its help shows it
        for action in parser._actions:
            if action.option_strings and action.dest != "help":
                assert action.help and action.help != argparse.SUPPRESS, (name, action.option_strings)
        with pytest.raises(SystemExit) as info:
            main([name, "--help"])
        assert info.value.code == 0
        out = capsys.readouterr().out
        assert out.startswith(f"usage: safeplan {name}")
        for action in parser._actions:
            if action.option_strings and action.dest != "help":
                assert action.option_strings[-1] in out, (name, action.option_strings)
    # no command: the help, on stderr, and exit status 2, as argparse does for any missing argument
    assert main([]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "demo" in err and "COMMAND" in err and "a COMMAND is required" in err


def test_demo_findings_say_what_the_run_measured():
    from safeplan.cli import demo_findings
    ms = [{"coverage": 1.0, "min_clearance": 0.42, "collision": False, "reached_goal": True, "time_to_goal": 11.25},
          {"coverage": 0.375, "min_clearance": -0.1, "collision": True, "reached_goal": False, "time_to_goal": None},
          {"coverage": None, "min_clearance": None, "collision": False, "reached_goal": False, "time_to_goal": None}]
    lines = demo_findings(["bafrs", "bayes", "frs"], ms).splitlines()
    assert lines[1].split() == ["bafrs", "coverage", "1.00,", "smallest", "clearance", "0.42", "m,", "reached",
                                "the", "goal", "in", "11.2", "s"]
    assert "coverage 0.38" in lines[2] and "-0.10 m" in lines[2] and lines[2].endswith("collided with a person")
    assert "coverage -" in lines[3] and lines[3].endswith("did not reach the goal")


def test_python_dash_m(tmp_path):
    r = subprocess.run([sys.executable, "-m", "safeplan", "run", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "--predictor" in r.stdout and "examples" in r.stdout
    r = subprocess.run([sys.executable, "-m", "safeplan"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "usage" in r.stderr.lower() and r.stdout == ""


TINY = str(ROOT / "sweeps" / "tiny.toml")
BAD_OPTIONS = [
    (["sweep", TINY, "--threads", "-3"], "--threads", "-3"),
    (["sweep", TINY, "--threads", "0"], "--threads", "0"),
    (["sweep", TINY, "--workers", "0"], "--workers", "0"),
    (["sweep", TINY, "--workers", "two"], "--workers", "'two'"),
    (["sweep", TINY, "--limit", "0"], "--limit", "0"),
    (["sweep", TINY, "--limit", "-1"], "--limit", "-1"),
    (["sweep", TINY, "--scheduler", "notanaddress"], "--scheduler", "'notanaddress'"),
    (["sweep", TINY, "--resume", "--force"], "--force", "--resume"),
    (["compare", "misspecified_goal", "--jobs", "0"], "--jobs", "0"),
    (["compare", "misspecified_goal", "--seeds", "0"], "--seeds", "0"),
    (["compare", "misspecified_goal", "--seeds", "-2"], "--seeds", "-2"),
    (["compare", "misspecified_goal", "--seed", "-1"], "--seed", "-1"),
    (["compare", "misspecified_goal", "--duration", "0"], "--duration", "0"),
    (["run", "--seed", "-1"], "--seed", "-1"),
    (["run", "--duration", "-2"], "--duration", "-2"),
    (["run", "--duration", "nan"], "--duration", "nan"),
    (["demo", "--duration", "0"], "--duration", "0"),
]


@pytest.mark.parametrize("argv, option, value", BAD_OPTIONS, ids=[" ".join(a[:1] + a[-2:]) for a, _, _ in BAD_OPTIONS])
def test_numeric_options_are_checked_before_anything_runs(tmp_path, capsys, argv, option, value):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(argv + ["--out", str(out)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "usage:" in err and option in err and value in err, err
    assert "Traceback" not in err and not out.exists()


@pytest.fixture
def readonly_dir(tmp_path):
    """A folder nobody can create files in (chmod, or `chattr +i` where the tests run as root)."""
    d = tmp_path / "readonly"
    d.mkdir()
    d.chmod(0o555)
    immutable = False
    if _writable(d):
        immutable = subprocess.run(["chattr", "+i", str(d)], capture_output=True).returncode == 0
    try:
        if _writable(d):
            pytest.skip("cannot make a read-only folder here")
        yield d
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(d)], capture_output=True)
        d.chmod(0o755)


def _writable(d):
    try:
        (d / ".probe").write_text("")
    except OSError:
        return False
    (d / ".probe").unlink()
    return True


@pytest.mark.parametrize("argv", [["run", "--duration", "1"], ["demo", "--duration", "1", "--no-animate"],
                                  ["compare", "misspecified_goal", "--duration", "1"], ["sweep", TINY]],
                         ids=["run", "demo", "compare", "sweep"])
@pytest.mark.parametrize("where", ["folder", "subfolder"])
def test_a_read_only_out_fails_before_simulating(readonly_dir, capsys, monkeypatch, argv, where):
    def no_simulation(*a, **k):
        raise AssertionError("simulated before checking --out")
    monkeypatch.setattr(sys.modules["safeplan.simulate"], "simulate", no_simulation)
    out = readonly_dir if where == "folder" else readonly_dir / "new"
    code, _, err = run(capsys, *argv, "--out", str(out), "--no-progress")
    assert code == 2, err
    assert str(out) in err and ("cannot write there" in err or "cannot create the folder" in err), err
    assert "Traceback" not in err and "simulated before" not in err


def test_compare_gives_the_metrics_of_run(tmp_path, capsys):
    """compare runs on the sweep machinery; `run` calls the closed loop directly: same episode, same metrics."""
    code, stdout, err = run(capsys, "compare", "misspecified_goal", "--predictors", "frs", "--planners", "spline",
                            "--seed", "3", "--duration", "1", "--json", "--no-progress")
    assert code == 0, err
    (episode,) = json.loads(stdout)["episodes"]
    code, stdout, err = run(capsys, "run", "misspecified_goal", "--predictor", "frs", "--planner", "spline",
                            "--seed", "3", "--duration", "1", "--json", "--out", str(tmp_path / "r"))
    assert code == 0, err
    single = json.loads(stdout)
    for name in ("min_distance", "path_length", "steps", "coverage", "success", "collision"):
        assert episode[name] == single[name], name
    assert episode["seed"] == single["seed"] == 3 and episode["steps"] >= 1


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
    # the verdicts are this run's own: one line per predictor, from the metrics written to metrics.json
    from safeplan.cli import demo_findings
    ms = json.loads((tmp_path / "d" / "metrics.json").read_text())
    findings = demo_findings(list(ms), list(ms.values()))
    assert findings in stdout and findings in (tmp_path / "d" / "metrics.md").read_text()
    assert "drives into the person" not in stdout


def test_errors_are_one_line_with_exit_status(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[world]\nbounds = [0, 0, 1]\n")
    code, _, err = run(capsys, "run", str(bad), "--out", str(tmp_path / "x"))
    assert code == 2 and "bad.toml" in err and "world.bounds" in err
    code, out, err = run(capsys, "check", str(bad), "misspecified_goal")
    assert code == 1 and "misspecified_goal.toml: ok" in out
    code, out, _ = run(capsys, "list")
    assert code == 0 and "misspecified_goal" in out


def test_compare_on_a_pool_gives_the_same_table_and_its_figure(tmp_path, capsys):
    """--jobs 2 runs on the sweep's local pool; its episodes come back to draw the figure (an Episode's
    occupancies do not pickle, so they travel as Episode.to_dict())."""
    args = ["compare", "misspecified_goal", "--predictors", "frs", "bayes", "--planners", "spline", "--duration", "1",
            "--json", "--no-progress"]
    code, one, err = run(capsys, *args)
    assert code == 0, err
    code, two, err = run(capsys, *args, "--jobs", "2", "--out", str(tmp_path / "c"))
    assert code == 0, err
    clock = {f"{what}_time_{stat}" for what in ("planning", "prediction", "step") for stat in ("mean", "max")}
    strip = lambda rows: [{k: v for k, v in r.items() if k not in clock} for r in rows]   # noqa: E731
    assert strip(json.loads(one)["episodes"]) == strip(json.loads(two)["episodes"])
    assert (tmp_path / "c" / "comparison_spline.png").stat().st_size > 1000


@pytest.mark.parametrize("argv", [["--alpha", "2"], ["--alpha", "0"], ["--horizon", "-1"], ["--step", "nan"],
                                  ["--max-samples", "0"]])
def test_calibrate_refuses_bad_numbers_before_reading_anything(capsys, tmp_path, argv):
    out = tmp_path / "cal.toml"
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "--train", "crowds_zara01", "--predictor", "cv", "--out", str(out), *argv])
    assert exc.value.code == 2 and not out.exists()
    assert argv[0] in capsys.readouterr().err


def test_check_validates_sweep_files_too(tmp_path, capsys):
    """`safeplan check` on a sweep file (path or shipped name) loads it as `safeplan sweep` would (every scenario
    built with every episode's overrides) and says how many episodes; a broken one names the file and the key."""
    code, out, err = run(capsys, "check", "tiny", "misspecified_goal")
    assert code == 0, err
    assert "tiny.toml: ok (sweep 'tiny':" in out and "episodes" in out and "misspecified_goal.toml: ok" in out
    bad = tmp_path / "bad_sweep.toml"
    bad.write_text('name = "bad"\n[[scenarios]]\nfile = "misspecified_goal"\n[set]\n"predictor.bafrs.delat" = 0.1\n'
                   '[axes]\npredictor = ["bafrs"]\n')
    code, out, err = run(capsys, "check", str(bad))
    assert code == 1 and "bad_sweep.toml" in err and "delat" in err, err
