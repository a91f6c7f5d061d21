"""Sweeps never destroy, mix or duplicate results: --force beside a user's files, --resume of a folder no sweep
wrote or of another sweep, two writers on one folder, broken rows, SIGTERM / SIGKILL of the sweep, bad options,
and sweep files built from random valid and invalid values (hypothesis)."""
from __future__ import annotations

import csv
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from safeplan.summary import read_results
from safeplan.sweep import (LOCK_FILE, MANIFEST_FILE, REJECTED_FILE, FolderLock, SweepError, check_scheduler,
                            identity_differences, load_sweep, prepare_out, read_manifest, run_sweep, scan_results,
                            sweep_from_dict)

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "sweeps" / "tiny.toml"
SCENARIO = ROOT / "scenarios" / "misspecified_goal.toml"
#: The coarse grids of sweeps/tiny.toml, episodes of 1 s.
COARSE = {"run.duration": 1.0, "predictor.horizon": 0.5, "predictor.step": 0.25, "predictor.r0": 0.2,
          "predictor.bafrs.cell": 0.25, "predictor.bafrs.belief_cells": 11, "predictor.frs.cell": 0.25,
          "predictor.bayes.cell": 0.1}


def small_sweep_text(duration: float = 1.0, seeds: int = 2, predictors=("frs",)) -> str:
    """A sweep file of `seeds` x predictors FRS-sized episodes (spline planner) on the misspecified-goal case."""
    lines = ['name = "small"', "[set]"]
    lines += [f'"{k}" = {json.dumps(v)}' for k, v in {**COARSE, "run.duration": duration}.items()]
    lines += ["[[scenarios]]", f'file = "{SCENARIO}"', 'label = "misspecified_goal"',
              "[axes]", f"predictor = {json.dumps(list(predictors))}", 'planner = ["spline"]', f"seeds = {seeds}"]
    return "\n".join(lines) + "\n"


def write_sweep(folder: Path, name: str = "small.toml", **kwargs) -> Path:
    p = folder / name
    p.write_text(small_sweep_text(**kwargs))
    return p


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """A finished 2-episode sweep (with its summary) to copy: (sweep file, output folder)."""
    base = tmp_path_factory.mktemp("small")
    f = write_sweep(base)
    out = base / "out"
    run = run_sweep(load_sweep(f), out, workers=1, progress=False, save_episodes=True)
    assert run.ran == 2 and run.errors == 0
    return f, out


def copy_run(small_run, tmp_path) -> Path:
    dest = tmp_path / "out"
    shutil.copytree(small_run[1], dest)
    return dest


def snapshot(folder: Path) -> dict:
    """{relative path: bytes} of every file under `folder`."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# -- issue 10.3: --force removes only what the sweep wrote -----------------------------------------------------

def test_force_removes_only_the_files_the_sweep_wrote(small_run, tmp_path):
    out = copy_run(small_run, tmp_path)
    listed = read_manifest(out)["files"]
    assert {"results.csv", "summary.md", "figures/rates.png", "sweep.toml", "episodes.json"} <= set(listed)
    assert len([n for n in listed if n.startswith("episodes/")]) == 2 and len(list(out.glob("episodes/*.npz"))) == 2
    mine = {"figures/my_plot.png": b"\x89PNG mine", "notes.txt": b"keep me", "data/raw.csv": b"1,2\n"}
    for name, data in mine.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(data)
    with prepare_out(out, load_sweep(small_run[0]), force=True) as folder:
        left = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}
        assert left == set(mine) | {LOCK_FILE}       # every file of the sweep gone (its manifest too), none of mine
        assert not (out / "episodes").exists() and (out / "figures").is_dir()   # emptied folders go, others stay
        assert folder.manifest["files"] == []
    # the whole command: the user's files survive a forced rerun, byte for byte
    run = run_sweep(load_sweep(small_run[0]), out, workers=1, force=True, progress=False)
    assert run.ran == 2
    for name, data in mine.items():
        assert (out / name).read_bytes() == data
    assert (out / "figures" / "rates.png").is_file() and len(read_results(out)) == 2


def test_force_refuses_before_removing_anything_when_a_user_file_is_in_the_way(small_run, tmp_path):
    out = copy_run(small_run, tmp_path)
    (out / "summary.md").unlink()
    (out / "summary.md").write_text("my own summary now\n")     # a user's file under a name the sweep writes ...
    folder = json.loads((out / MANIFEST_FILE).read_text())
    folder["files"].remove("summary.md")                       # ... that the manifest does not claim
    (out / MANIFEST_FILE).write_text(json.dumps(folder))
    before = snapshot(out)
    with pytest.raises(SweepError, match=r"refusing to overwrite .*summary\.md"):
        run_sweep(load_sweep(small_run[0]), out, force=True, progress=False)
    assert snapshot(out) == before                             # the sweep's old results are still there too


def test_force_without_a_manifest_removes_nothing_and_never_overwrites(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.md").write_text("my own summary\n")
    (out / "figures").mkdir()
    (out / "figures" / "rates.png").write_bytes(b"my figure")
    before = snapshot(out)
    with pytest.raises(SweepError, match=r"refusing to overwrite .*summary\.md.*not written by this sweep"):
        run_sweep(load_sweep(TINY), out, force=True, progress=False)
    assert snapshot(out) == before


# -- issue 10.4 and 10.5: --resume only a folder of the same sweep ---------------------------------------------

def test_resume_refuses_a_folder_no_sweep_wrote(tmp_path, capsys):
    from safeplan.cli import main
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.md").write_text("my notes\n")
    with pytest.raises(SweepError, match=r"--resume: this folder was not written by a sweep"):
        run_sweep(load_sweep(TINY), out, resume=True, progress=False)
    assert main(["sweep", str(TINY), "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "not written by a sweep" in capsys.readouterr().err
    assert snapshot(out) == {"summary.md": b"my notes\n"}


def test_resume_with_another_sweep_names_the_keys_that_differ(small_run, tmp_path):
    out = copy_run(small_run, tmp_path)
    before = snapshot(out)
    variant = write_sweep(tmp_path, "variant.toml", duration=6.0, seeds=3)
    with pytest.raises(SweepError, match="holds another sweep") as info:
        run_sweep(load_sweep(variant), out, resume=True, progress=False)
    message = str(info.value)
    assert "set.run.duration: 6.0 in this sweep, 1.0 in the folder's" in message
    assert "axes.seed: [0, 1, 2] in this sweep, [0, 1] in the folder's" in message
    assert snapshot(out) == before


def test_identity_is_the_resolved_contents_not_the_spelling(tmp_path):
    a = load_sweep(write_sweep(tmp_path, "a.toml"))
    text = small_sweep_text().replace('name = "small"', 'name = "renamed"\ndescription = "other words"')
    text = text.replace('"run.duration" = 1.0', "duration = 1.0").replace("seeds = 2", "seed = [0, 1]")
    (tmp_path / "b.toml").write_text(text)
    b = load_sweep(tmp_path / "b.toml")
    assert a.identity == b.identity and identity_differences(a.identity, b.identity) == []
    raw = {"set": COARSE, "scenarios": [{"file": str(SCENARIO)}], "axes": {"predictor": ["frs"]}}
    c = sweep_from_dict(raw, source="c", base=ROOT)
    scen = tmp_path / "edited.toml"
    scen.write_text(SCENARIO.read_text().replace("speed = ", "speed = 0.77 #", 1))
    d = sweep_from_dict({**raw, "scenarios": [{"file": str(scen), "label": "misspecified_goal"}]}, source="d",
                        base=ROOT)
    diff = identity_differences(c.identity, d.identity)
    assert any(line.startswith("scenarios.misspecified_goal.content") for line in diff), diff


# -- issue 10.6: one writer per folder ---------------------------------------------------------------------------

def _start_sweep(sweep_file: Path, out: Path, *extra) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "safeplan.sweep", str(sweep_file), "--out", str(out),
                             "--workers", "1", "--no-progress", *extra], cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _wait_for(predicate, proc, timeout: float = 120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the sweep ended early: {proc.stderr.read().decode()[-2000:]}")
        time.sleep(0.1)
    raise AssertionError("timed out")


def test_a_second_writer_is_refused_while_the_first_runs(tmp_path):
    f = write_sweep(tmp_path, seeds=3)
    out = tmp_path / "out"
    proc = _start_sweep(f, out)
    try:
        _wait_for(lambda: (out / LOCK_FILE).is_file(), proc)
        with pytest.raises(SweepError, match=rf"another sweep is writing this folder: process {proc.pid} on "
                                             rf"{socket.gethostname()}"):
            run_sweep(load_sweep(f), out, resume=True, workers=1, progress=False)
        assert proc.wait(timeout=300) == 0, proc.stderr.read().decode()[-2000:]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    ids = [r["episode_id"] for r in read_results(out)]
    assert len(ids) == len(set(ids)) == 3
    assert not (out / LOCK_FILE).exists()
    # afterwards the folder is free again: resuming finds nothing to do
    run = run_sweep(load_sweep(f), out, resume=True, progress=False, summary=False)
    assert run.ran == 0 and run.skipped == 3


def test_lock_owner_stale_and_foreign_locks(tmp_path):
    lock = tmp_path / LOCK_FILE
    held = FolderLock.acquire(lock)
    with pytest.raises(SweepError, match=rf"process {os.getpid()} on {socket.gethostname()}"):
        FolderLock.acquire(lock)                            # a live owner (this very process)
    held.release()
    assert not lock.exists()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()                                             # its pid is free now: a stale lock
    lock.write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname(), "start": None}))
    FolderLock.acquire(lock).release()
    lock.write_text(json.dumps({"pid": 1, "host": "some-other-host", "since": "yesterday"}))
    with pytest.raises(SweepError, match=r"process 1 on some-other-host .*if no such process runs, delete"):
        FolderLock.acquire(lock)
    assert json.loads(lock.read_text())["host"] == "some-other-host"    # left alone


# -- issue 10.7: only complete rows count ------------------------------------------------------------------------

def _columns(out: Path) -> list:
    return json.loads((out / "episodes.json").read_text())["columns"]


def test_a_broken_row_in_the_middle_is_rerun_and_kept_aside(small_run, tmp_path):
    out = copy_run(small_run, tmp_path)
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    assert len(lines) == 3
    broken = ",".join(lines[1].split(",")[:9]) + "\r\n"     # the first row cut to 9 fields, the second intact
    (out / "results.csv").write_text(lines[0] + broken + lines[2])
    run = run_sweep(load_sweep(small_run[0]), out, workers=1, resume=True, progress=False, summary=False)
    assert run.ran == 1 and run.skipped == 1
    assert [(n, why) for n, why, _ in run.rejected] == [(2, f"9 fields, the table has {len(_columns(out))}")]
    rows = read_results(out)
    assert sorted(r["episode_id"] for r in rows) == sorted(r["episode_id"] for r in read_results(small_run[1]))
    assert all(r["status"] == "ok" and isinstance(r["wall_time"], float) for r in rows)
    assert (out / REJECTED_FILE).read_text().splitlines()[1] == broken.rstrip("\r\n")
    assert REJECTED_FILE in read_manifest(out)["files"]


def test_the_summary_reads_complete_rows_only(small_run, tmp_path):
    lines = (small_run[1] / "results.csv").read_text().splitlines(keepends=True)
    f = tmp_path / "results.csv"
    quote = lines[1].index('"')                              # cut inside the quoted JSON column
    f.write_text(lines[0] + lines[1][:quote + 3] + "\r\n" + lines[2] + lines[2])
    with pytest.warns(UserWarning, match=r"2 rows left out \(line 2: (not CSV|\d+ fields)[^;]*; line 4: a second row"):
        rows = read_results(f)
    assert [r["episode_id"] for r in rows] == [next(csv.reader([lines[2]]))[0]]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_no_damaged_row_counts_as_done(small_run, tmp_path_factory, data):
    """Any strict prefix of a row, any duplicate and any garbage in the id, status or time columns: not done."""
    out = tmp_path_factory.mktemp("scan")
    lines = (small_run[1] / "results.csv").read_text().splitlines(keepends=True)
    header, rows = lines[0], lines[1:]
    victim = data.draw(st.sampled_from(range(len(rows))))
    row = rows[victim]
    body = row.rstrip("\r\n")
    kind = data.draw(st.sampled_from(["prefix", "duplicate", "field"]))
    if kind == "prefix":
        cut = data.draw(st.integers(1, len(body) - 1))
        damaged = body[:cut] + "\r\n"
        table = rows[:victim] + [damaged] + rows[victim + 1:]
    elif kind == "duplicate":
        table = rows + [row]
    else:
        columns = next(csv.reader([header]))
        fields = next(csv.reader([body]))
        col = data.draw(st.sampled_from(["episode_id", "status", "wall_time", "cpu_time", "seed"]))
        fields[columns.index(col)] = data.draw(st.sampled_from(["", "x", "0xzz", "okay", "nan?"]))
        buf = io.StringIO()
        csv.writer(buf).writerow(fields)
        table = rows[:victim] + [buf.getvalue()] + rows[victim + 1:]
    (out / "results.csv").write_text(header + "".join(table))
    columns = next(csv.reader([header]))
    scan = scan_results(out / "results.csv", columns)
    ids = [next(csv.reader([r]))[0] for r in rows]
    expected = set(ids) if kind == "duplicate" else set(ids) - {ids[victim]}
    assert scan.done == expected and len(scan.rejected) == 1
    kept = rows if kind == "duplicate" else rows[:victim] + rows[victim + 1:]
    assert (out / "results.csv").read_text() == header + "".join(kept)     # the others untouched, in order


# -- issue 10.8: the workers end with the sweep -------------------------------------------------------------------

def _children(pid: int) -> list:
    """Pids of the processes whose parent is `pid` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state in ("Z", "X")


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc to find the workers")
@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_workers_end_with_the_sweep(tmp_path, how):
    f = write_sweep(tmp_path, duration=40.0, seeds=2)
    out = tmp_path / "out"
    proc = _start_sweep(f, out)
    try:
        _wait_for(lambda: any("spawn_main" in _cmdline(c) for c in _children(proc.pid))
                  and (out / "results.csv").is_file(), proc)
        time.sleep(1.0)                                     # the worker is inside its first episode
        children = _children(proc.pid)
        assert any("spawn_main" in _cmdline(c) for c in children)
        os.kill(proc.pid, how)                              # the sweep only, not its process group
        code = proc.wait(timeout=60)
        if how == signal.SIGTERM:
            assert code == 130, proc.stderr.read().decode()[-2000:]
            assert "interrupted" in proc.stderr.read().decode()
            assert not (out / LOCK_FILE).exists()
        else:
            assert code == -signal.SIGKILL
        _wait_for(lambda: all(_gone(c) for c in children), None, timeout=15.0)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)             # whatever is left of the group, reparented or not
        except ProcessLookupError:
            pass
        proc.wait()
    if how == signal.SIGKILL:                               # the stale lock does not block the next run
        with prepare_out(out, load_sweep(f), resume=True):
            pass


# -- issue 10.10 and 10.11: options checked up front ---------------------------------------------------------------

@pytest.mark.parametrize("kwargs, problem", [
    ({"threads": -3}, "--threads: must be at least 1, got -3"),
    ({"threads": 0}, "--threads: must be at least 1, got 0"),
    ({"workers": 0}, "--workers: must be at least 1, got 0"),
    ({"limit": 0}, "--limit: must be at least 1, got 0"),
    ({"limit": -1}, "--limit: must be at least 1, got -1"),
    ({"workers": 1.5}, "--workers: must be a whole number, got 1.5"),
    ({"scheduler": "notanaddress"}, "--scheduler: 'notanaddress' is not a Dask scheduler address"),
    ({"resume": True, "force": True}, "--resume and --force contradict each other"),
])
def test_bad_run_options_fail_before_anything_is_written(tmp_path, kwargs, problem):
    out = tmp_path / "out"
    with pytest.raises(SweepError, match=problem.replace("[", r"\[")):
        run_sweep(load_sweep(TINY), out, progress=False, **kwargs)
    assert not out.exists()


def test_an_unreachable_scheduler_leaves_no_trace(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import safeplan.sweep.runner as runner
    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", "1s")
    out = tmp_path / "out"
    with pytest.raises(SweepError, match=r"--scheduler tcp://127\.0\.0\.1:9: cannot connect to the Dask scheduler"):
        run_sweep(load_sweep(TINY), out, scheduler="tcp://127.0.0.1:9", progress=False)
    assert not out.exists()                 # a later run without --resume is not refused


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tcp://scheduler-1.lab.example:8786", "host:8786",
                                     "tls://10.0.0.2:8786", "tcp://[::1]:8786", "inproc://10.0.0.1/123/1",
                                     "tcp://localhost"])
def test_scheduler_addresses_that_dask_accepts(address):
    assert check_scheduler(address) == address


@pytest.mark.parametrize("address", ["notanaddress", "", "tcp://", "http://host:8786", "host:99999",
                                     "tcp://host:port", "host", "tcp://a b:1"])
def test_scheduler_addresses_that_are_not(address):
    with pytest.raises(SweepError, match="--scheduler"):
        check_scheduler(address)


def test_dry_run_into_a_closed_pipe_ends_quietly(tmp_path):
    f = tmp_path / "many.toml"
    f.write_text(small_sweep_text(seeds=20000))           # 20000 lines: far more than a pipe buffer
    r = subprocess.run(["bash", "-o", "pipefail", "-c",
                        f"'{sys.executable}' -m safeplan sweep '{f}' --out '{tmp_path / 'x'}' --dry-run | head -3"],
                       cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert len(r.stdout.splitlines()) == 3 and "20000 episodes" in r.stdout
    assert "Traceback" not in r.stderr and "BrokenPipeError" not in r.stderr, r.stderr
    assert r.returncode == 141
    assert not (tmp_path / "x").exists()


# -- sweep files from random valid and invalid values ----------------------------------------------------------------

PREDICTORS = st.lists(st.sampled_from(["bafrs", "bayes", "frs"]), min_size=1, max_size=3, unique=True)
PLANNERS = st.lists(st.sampled_from(["nlp", "spline"]), min_size=1, max_size=2, unique=True)
VALID_AXES = st.fixed_dictionaries({"predictor": PREDICTORS, "planner": PLANNERS}, optional={
    "seeds": st.integers(1, 3),
    "delta": st.lists(st.floats(0.01, 0.3), min_size=1, max_size=2, unique=True),
    "duration": st.lists(st.floats(0.5, 3.0), min_size=1, max_size=2, unique=True),
    "prior": st.lists(st.floats(0.05, 0.95), min_size=1, max_size=2, unique=True),
    "gamma": st.lists(st.floats(0.0, 2.0), min_size=1, max_size=2, unique=True)})
JUNK = st.one_of(st.text(max_size=5), st.booleans(), st.dictionaries(st.just("a"), st.integers(), max_size=1),
                 st.lists(st.integers(), max_size=2))
#: (where in the sweep, key named in the error, strategy of invalid values)
INVALID = [
    ("axes", "predictor", st.one_of(st.just([]), st.lists(st.text(min_size=1, max_size=6).filter(
        lambda s: s not in ("bafrs", "bayes", "frs")), min_size=1, max_size=2), st.integers())),
    ("axes", "planner", st.one_of(st.lists(st.integers(), min_size=1, max_size=2), st.just("nlp"))),
    ("axes", "seeds", st.one_of(st.integers(max_value=0), st.floats(0.1, 5), st.text(max_size=3), st.booleans())),
    ("axes", "seed", st.one_of(st.lists(st.integers(max_value=-1), min_size=1, max_size=2),
                               st.lists(st.floats(0.1, 9), min_size=1, max_size=1), st.just([1, 1]))),
    ("axes", "delta", st.one_of(st.floats(0.01, 0.3), st.just([]), st.lists(st.floats(-5, -0.01), min_size=1,
                                                                            max_size=1), st.lists(JUNK, min_size=1,
                                                                                                  max_size=1))),
    ("axes", "duration", st.one_of(st.lists(st.floats(-10, 0), min_size=1, max_size=1),
                                   st.lists(st.text(max_size=4), min_size=1, max_size=1))),
    ("axes", "prior", st.lists(st.one_of(st.floats(1.01, 9), st.floats(-9, -0.01), st.text(max_size=3)),
                               min_size=1, max_size=1)),
    ("axes", "gamma", st.lists(st.floats(-9, -0.01), min_size=1, max_size=1)),
    ("axes", "humans[0].speed", st.lists(st.one_of(st.floats(-5, -0.01), st.text(max_size=3)), min_size=1,
                                         max_size=1)),
    ("axes", "humans[4].speed", st.just([1.0])),
    ("axes", "scenarios", st.one_of(st.just(["nowhere"]), st.just([]), st.integers())),
    ("set", "run.duration", st.one_of(st.floats(-9, 0), st.text(max_size=3))),
    ("set", "predictor.bafrs.belief_cells", st.one_of(st.integers(-3, 4), st.text(max_size=3))),
    ("top", "name", st.one_of(st.integers(), st.lists(st.text(max_size=2), max_size=2))),
    ("top", "axis", st.just({"predictor": ["frs"]})),
    ("top", "scenarios", st.one_of(st.just([]), st.just([{"file": "missing.toml"}]), st.just([{"path": "x"}]))),
]
ALIAS_KEYS = {"delta": "predictor.bafrs.delta", "duration": "run.duration", "prior": "model.prior",
              "gamma": "predictor.gamma", "seeds": "seeds", "seed": "seed"}


def _raw(axes: dict) -> dict:
    return {"set": dict(COARSE), "scenarios": [{"file": str(SCENARIO)}], "axes": axes}


def _toml(value) -> str:
    """`value` as a TOML value (inline tables and arrays)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):     # JSON's escapes are TOML's, but for characters beyond the BMP and DEL
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"


def _sweep_file(raw: dict) -> Path:
    """A sweep file on disk holding `raw` (every top-level key as `key = value`)."""
    import tempfile
    fd, name = tempfile.mkstemp(suffix=".toml", prefix="random-sweep-")
    with os.fdopen(fd, "w") as f:
        f.write("".join(f"{json.dumps(k)} = {_toml(v)}\n" for k, v in raw.items()))
    return Path(name)


@settings(max_examples=60, deadline=None)
@given(axes=VALID_AXES)
def test_valid_random_sweep_files_load_and_expand(axes):
    f = _sweep_file(_raw(axes))
    try:
        sweep = load_sweep(f)
    finally:
        f.unlink()
    ids = [e.episode_id for e in sweep.episodes]
    assert len(ids) == len(set(ids)) >= 1
    assert {e.predictor for e in sweep.episodes} == set(axes["predictor"])
    assert {e.planner for e in sweep.episodes} == set(axes["planner"])
    # every combination is there once: the predictors that do not read delta are not multiplied by it
    per_kind = {p: len(axes.get("duration", [0])) * len(axes.get("prior", [0])) * len(axes.get("gamma", [0]))
                * axes.get("seeds", 1) * (len(axes.get("delta", [0])) if p == "bafrs" else 1)
                for p in axes["predictor"]}
    assert len(sweep) == sum(per_kind.values()) * len(axes["planner"])


@settings(max_examples=150, deadline=None)
@given(data=st.data(), axes=VALID_AXES)
def test_invalid_random_values_give_a_sweep_error_naming_the_key(data, axes):
    where, key, values = data.draw(st.sampled_from(INVALID))
    value = data.draw(values)
    raw = _raw(dict(axes))
    if key in ("delta", "predictor.bafrs.belief_cells") and "bafrs" not in raw["axes"]["predictor"]:
        raw["axes"]["predictor"] = ["bafrs"] + raw["axes"]["predictor"]   # only the BA-FRS reads them
    if where == "axes":
        raw["axes"].pop("seed" if key == "seeds" else "seeds" if key == "seed" else key, None)
        raw["axes"][key] = value
    elif where == "set":
        raw["set"][key] = value
        raw["axes"].pop({"run.duration": "duration"}.get(key, key), None)    # an axis would replace it
    else:
        raw[key] = value
    f = _sweep_file(raw)
    try:
        load_sweep(f)
    except SweepError as exc:
        message = str(exc)
    else:
        raise AssertionError(f"accepted {where} {key} = {value!r}")
    finally:
        f.unlink()
    assert message.startswith(f"{f}: ")                   # the file, then the key
    assert key in message or ALIAS_KEYS.get(key, key) in message, message
