"""Packaging: the shipped scenarios, sweeps and ETH/UCY recordings are package data, so a non-editable install
finds them; the wheel built from the checkout (offline) holds them, and the code run from the unpacked wheel,
outside the checkout, lists and loads them."""
from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import safeplan
from safeplan.recorded import ethucy_dir
from safeplan.scenario import SCENARIO_DIR, list_scenarios, load_scenario
from safeplan.sweep import SWEEP_DIR, SweepError, find_sweep, list_sweeps, load_sweep

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(safeplan.__file__).resolve().parent


def test_shipped_files_live_inside_the_package():
    assert SCENARIO_DIR.resolve().parent == PACKAGE and SWEEP_DIR.resolve().parent == PACKAGE
    assert {"misspecified_goal", "two_goals", "irrational", "crossing", "eth_replay"} <= set(list_scenarios())
    assert {"tiny", "readme"} <= set(list_sweeps())
    # in a checkout the top-level folders are the same files
    for top, inside in ((ROOT / "scenarios", SCENARIO_DIR), (ROOT / "sweeps", SWEEP_DIR)):
        if top.exists():
            assert top.resolve() == inside.resolve()


def test_a_shipped_sweep_loads_by_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert find_sweep("tiny") == SWEEP_DIR / "tiny.toml" and find_sweep("tiny.toml") == SWEEP_DIR / "tiny.toml"
    sweep = load_sweep("tiny")
    assert sweep.name == "tiny" and len(sweep) > 0
    with pytest.raises(SweepError, match=r"nope: no such sweep file \(shipped sweeps, usable by name: .*tiny"):
        load_sweep("nope")
    with pytest.raises(SweepError, match="no such sweep file"):
        load_sweep("sub/tiny.toml")            # a name is a bare name; a path must exist


def _setuptools_version() -> tuple:
    try:
        return tuple(int(x) for x in importlib.metadata.version("setuptools").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return (0, 0)


def _shipped(folder: Path, package_dir: str) -> set:
    """Wheel member names of every file below `folder` (a folder of the package), as `package_dir/...`."""
    return {f"{package_dir}/{p.relative_to(folder).as_posix()}" for p in folder.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


@pytest.mark.slow
@pytest.mark.skipif(_setuptools_version() < (77, 0),
                    reason="building the wheel offline needs setuptools >= 77 in this environment: "
                           "pip install -e '.[test]'")
def test_wheel_holds_the_shipped_data_and_works_outside_the_checkout(tmp_path):
    # build from a copy, so the checkout gets no build/ or egg-info folder
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for pkg in ("reach", "safeplan"):
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    dist = tmp_path / "dist"
    env = dict(os.environ, PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                           "-w", str(dist), str(src)], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    wheels = list(dist.glob("safeplan-*.whl"))
    assert len(wheels) == 1
    with zipfile.ZipFile(wheels[0]) as z:
        names = set(z.namelist())
        z.extractall(tmp_path / "unpacked")
    expected = (_shipped(SCENARIO_DIR, "safeplan/scenarios") | _shipped(SWEEP_DIR, "safeplan/sweeps")
                | _shipped(ethucy_dir(), "safeplan/data/ethucy"))
    assert "safeplan/scenarios/misspecified_goal.toml" in expected and "safeplan/data/ethucy/biwi_eth.txt" in expected
    assert expected <= names, sorted(expected - names)
    assert not any(n.startswith(("tests/", "scenarios/", "sweeps/")) for n in names)
    # the unpacked wheel, run from elsewhere, finds its own scenarios, sweeps and recordings
    code = ("import safeplan.scenario as s, safeplan.sweep as w, safeplan.recorded as r; "
            "print(s.SCENARIO_DIR); print(','.join(s.list_scenarios())); "
            "print(s.load_scenario('eth_replay').humans[0].behaviour.source != ''); "
            "print(len(w.load_sweep('tiny'))); print(r.ethucy_dir())")
    run_env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "SAFEPLAN_ETHUCY")}
    run_env["PYTHONPATH"] = str(tmp_path / "unpacked")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path,
                         env=run_env)
    assert out.returncode == 0, out.stderr[-3000:]
    scen_dir, names_listed, replay_ok, n_episodes, data_dir = out.stdout.split("\n")[:5]
    assert Path(scen_dir).is_relative_to(tmp_path / "unpacked")
    assert names_listed.split(",") == list_scenarios()
    assert replay_ok == "True" and int(n_episodes) == len(load_sweep(SWEEP_DIR / "tiny.toml"))
    assert Path(data_dir).is_relative_to(tmp_path / "unpacked")
    assert load_scenario("eth_replay").name                     # and the checkout's copy still loads
