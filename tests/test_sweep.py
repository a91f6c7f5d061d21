"""safeplan.sweep: loading and expanding sweep files, the local pool, a Dask LocalCluster, resume, bad input."""
from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from safeplan.errors import SafeplanError
from safeplan.summary import read_results
from safeplan.sweep import (SweepError, episode_id, load_sweep, parse_key, prepare_out, read_done, run_sweep,
                            set_key, sweep_from_dict)

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "sweeps" / "tiny.toml"
SCENARIO = ROOT / "scenarios" / "misspecified_goal.toml"
#: Columns that are wall-clock measurements or say where a row ran: they differ between runs.
NOT_REPRODUCIBLE = {"wall_time", "cpu_time", "worker", "planning_time_mean", "planning_time_max",
                    "prediction_time_mean", "prediction_time_max", "step_time_mean", "step_time_max"}


def _reproducible(rows):
    return {r["episode_id"]: {k: v for k, v in r.items() if k not in NOT_REPRODUCIBLE} for r in rows}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep-local")
    run = run_sweep(load_sweep(TINY), out, workers=2, progress=False)
    return out, run


# -- the sweep file --------------------------------------------------------------------------------------------

def test_tiny_sweep_expands_to_every_combination():
    sweep = load_sweep(TINY)
    assert len(sweep) == 3 * 2 * 2
    combos = {(e.predictor, e.planner, e.seed) for e in sweep.episodes}
    assert len(combos) == 12
    assert len({e.episode_id for e in sweep.episodes}) == 12


def test_episode_ids_are_stable_and_depend_on_source_overrides_and_seed():
    a = episode_id("../scenarios/x.toml", [("run.duration", 2.0)], 0)
    assert a == episode_id("../scenarios/x.toml", [("run.duration", 2.0)], 0)
    assert len(a) == 16 and int(a, 16) >= 0
    assert a != episode_id("../scenarios/x.toml", [("run.duration", 2.0)], 1)
    assert a != episode_id("../scenarios/x.toml", [("run.duration", 3.0)], 0)
    assert a != episode_id("../scenarios/y.toml", [("run.duration", 2.0)], 0)
    # loading the same file from another working directory gives the same ids
    here = {e.episode_id for e in load_sweep(TINY).episodes}
    cwd = os.getcwd()
    try:
        os.chdir(ROOT / "sweeps")
        there = {e.episode_id for e in load_sweep("tiny.toml").episodes}
    finally:
        os.chdir(cwd)
    assert here == there


def test_dotted_keys():
    assert parse_key("humans[0].model.prior") == ["humans", 0, "model", "prior"]
    assert parse_key("humans.0.model.prior") == ["humans", 0, "model", "prior"]
    assert parse_key("humans[*].speed") == ["humans", "*", "speed"]
    data = {"humans": [{"speed": 1}, {"speed": 2}], "run": {}}
    set_key(data, parse_key("humans[*].speed"), 0.5)
    set_key(data, parse_key("predictor.bafrs.delta"), 0.1)
    set_key(data, parse_key("run.seed"), 3)
    assert data == {"humans": [{"speed": 0.5}, {"speed": 0.5}], "run": {"seed": 3},
                    "predictor": {"bafrs": {"delta": 0.1}}}
    with pytest.raises(ValueError, match=r"humans\[2\]: out of range, the scenario has 2"):
        set_key(data, parse_key("humans[2].speed"), 1.0)
    with pytest.raises(ValueError):
        parse_key("run..seed")


def _sweep(**tables):
    base = {"scenarios": [{"file": str(SCENARIO)}], "axes": {"predictor": ["frs"], "planner": ["spline"]}}
    base.update(tables)
    return sweep_from_dict(base, source="test.toml", base=ROOT)


def test_options_of_other_kinds_do_not_multiply_episodes():
    sweep = _sweep(axes={"predictor": ["bafrs", "bayes"], "planner": ["spline"], "delta": [0.1, 0.3]})
    kinds = sorted(e.predictor for e in sweep.episodes)
    assert kinds == ["bafrs", "bafrs", "bayes"]
    assert {e.params["delta"] for e in sweep.episodes if e.predictor == "bafrs"} == {0.1, 0.3}
    assert [e.params["delta"] for e in sweep.episodes if e.predictor == "bayes"] == [None]


def test_union_of_grids_and_prior_alias():
    sweep = _sweep(axes=[{"predictor": ["frs"], "planner": ["spline"], "seeds": 2},
                         {"predictor": ["bayes"], "planner": ["spline"], "prior": [0.2, 0.5]}])
    assert len(sweep) == 2 + 2          # frs x 2 seeds, bayes x 2 priors
    prior_eps = [e for e in sweep.episodes if e.predictor == "bayes"]
    assert sorted(e.params["prior"] for e in prior_eps) == [0.2, 0.5]
    job = [e for e in prior_eps if e.params["prior"] == 0.2][0].job(sweep.scenarios)
    assert job["data"]["humans"][0]["model"]["prior"] == [0.2, 0.8]


# -- bad sweep files -----------------------------------------------------------------------------------------

BAD = [
    ("name = [", "not valid TOML"),
    ('[[scenarios]]\nfile = "{s}"\n[axis]\npredictor = ["frs"]', r"axis: unknown key; did you mean 'axes'\?"),
    ('[[scenarios]]\nfile = "{s}"', r"axes: missing \(required\)"),
    ('[[scenarios]]\nfile = "nowhere.toml"\n[axes]\nseeds = 1', r"scenarios\[0\]\.file: 'nowhere.toml'"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\npredictor = ["bafrs", "magic"]', r"axes\.predictor: 'magic' is not one of"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\ndelta = 0.1', r"axes\.delta: an axis must be a non-empty list"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\nseeds = 0', r"axes\.seeds: must be a positive number of seeds"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\nseeds = 1\nscenarios = ["other"]',
     r"axes\.scenarios: no scenario labelled 'other'"),
    ('[set]\n"run.duraton" = 3.0\n[[scenarios]]\nfile = "{s}"\n[axes]\nseeds = 1',
     r"misspecified_goal\.toml.*run\.duraton: unknown key; did you mean 'duration'\?"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\n"humans[3].speed" = [0.5]',
     r"humans\[3\]: out of range, the scenario has 1 of them"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\n"run.duration" = [-1.0]', r"run\.duration: must be positive"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\n"predictor.bafrs.nonsense" = [1]', r"predictor\.bafrs.*nonsense"),
    ('[[scenarios]]\nfile = "{s}"\n[axes]\nplanner = ["spline"]\n"planner.spline.nonsense" = [1]',
     r"planner\.spline\.nonsense: not an option of the spline planner"),
]


@pytest.mark.parametrize("text, problem", BAD, ids=[p for _, p in BAD])
def test_malformed_sweep_file_gives_a_clear_error(tmp_path, text, problem):
    f = tmp_path / "bad_sweep.toml"
    f.write_text(text.replace("{s}", str(SCENARIO)))
    with pytest.raises(SweepError, match=problem) as info:
        load_sweep(f)
    assert str(f) in str(info.value)            # the message names the file
    assert isinstance(info.value, SafeplanError) and isinstance(info.value, ValueError)


def test_out_folder_is_never_overwritten(tmp_path):
    (tmp_path / "results.csv").write_text("mine\n")
    (tmp_path / "notes.txt").write_text("keep me\n")
    with pytest.raises(SweepError, match="--out is not empty; add --resume .* or --force"):
        prepare_out(tmp_path)
    # no manifest: nothing here was written by a sweep, so --force removes nothing and refuses to write over it
    with pytest.raises(SweepError, match=r"refusing to overwrite .*results\.csv: not written by this sweep"):
        prepare_out(tmp_path, force=True, will_write=["results.csv"])
    assert (tmp_path / "results.csv").read_text() == "mine\n"
    assert (tmp_path / "notes.txt").read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "results.csv"]   # no lock left behind


# -- running -------------------------------------------------------------------------------------------------

def test_local_pool_writes_one_row_per_episode_and_a_summary(local_run):
    out, run = local_run
    rows = read_results(out)
    sweep = load_sweep(TINY)
    assert run.ran == 12 and run.errors == 0 and not run.interrupted
    assert sorted(r["episode_id"] for r in rows) == sorted(e.episode_id for e in sweep.episodes)
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    assert all(isinstance(r["min_distance"], float) and r["steps"] >= 1 for r in rows)
    assert {r["predictor"] for r in rows} == {"bafrs", "bayes", "frs"}
    assert (out / "summary.md").read_text().count("| bafrs |") == 2
    assert (out / "figures" / "rates.png").stat().st_size > 1000
    assert (out / "sweep.toml").read_bytes() == TINY.read_bytes()


def test_resume_with_nothing_left_runs_nothing(local_run):
    out, _ = local_run
    run = run_sweep(load_sweep(TINY), out, resume=True, progress=False, summary=False)
    assert run.ran == 0 and run.skipped == 12
    assert len(read_results(out)) == 12


def test_dask_local_cluster_gives_the_same_rows(local_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    out, _ = local_run
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        run = run_sweep(load_sweep(TINY), tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False,
                        summary=False)
    assert run.ran == 12 and run.errors == 0
    assert _reproducible(read_results(tmp_path / "dask")) == _reproducible(read_results(out))


def test_resume_after_a_killed_run(local_run, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "safeplan.sweep", str(TINY), "--out", str(out), "--workers", "1",
                             "--no-progress"], cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    results = out / "results.csv"
    deadline = time.monotonic() + 150
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and results.read_text().count("\n") >= 1 + 3:   # header + 3 rows
                break
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)   # the sweep and its worker process, at once
        proc.wait()
    assert proc.returncode != 0, proc.stderr.read().decode()[-2000:]
    before = read_results(out)
    assert 3 <= len(before) < 12
    run = run_sweep(load_sweep(TINY), out, workers=2, resume=True, progress=False, summary=False)
    after = read_results(out)
    ids = [r["episode_id"] for r in after]
    assert len(ids) == len(set(ids)) == 12                       # every episode once
    assert run.skipped == len(before) and run.ran == 12 - len(before)
    assert [r["episode_id"] for r in after[:len(before)]] == [r["episode_id"] for r in before]
    assert _reproducible(after) == _reproducible(read_results(local_run[0]))


def test_a_row_cut_short_by_a_kill_is_dropped(local_run, tmp_path):
    src = local_run[0] / "results.csv"
    lines = src.read_text().splitlines(keepends=True)
    f = tmp_path / "results.csv"
    f.write_text("".join(lines[:4]) + lines[4][:30])       # header, 3 rows, and a third of the 4th
    with open(src, newline="") as fh:
        columns = next(csv.reader(fh))
    done = read_done(f, columns)
    assert len(done) == 3
    assert f.read_text() == "".join(lines[:4])


def test_results_of_another_sweep_are_not_mixed_in(tmp_path):
    sweep = load_sweep(TINY)
    with prepare_out(tmp_path, sweep) as folder:       # a folder of this sweep (its manifest) ...
        folder.record("results.csv")
    (tmp_path / "results.csv").write_text("episode_id,something_else\nabc,1\n")   # ... with another table
    with pytest.raises(SweepError, match="columns differ"):
        run_sweep(sweep, tmp_path, resume=True, progress=False)
    assert (tmp_path / "results.csv").read_text() == "episode_id,something_else\nabc,1\n"


def test_command_line(tmp_path, capsys):
    from safeplan.cli import main
    assert main(["sweep", str(TINY), "--out", str(tmp_path / "dry"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "12 episodes over 1 scenarios" in out and out.count("misspecified_goal") == 12
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "results.csv").write_text("someone's results\n")
    assert main(["sweep", str(TINY), "--out", str(tmp_path / "full")]) == 2
    assert "--out is not empty" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(f'[[scenarios]]\nfile = "{SCENARIO}"\n[axes]\ndelta = 0.1\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "axes.delta: an axis must be a non-empty list" in err
