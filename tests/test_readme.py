"""The README's quick tour runs as written (every ```python block, in order) and gives what it says."""
from __future__ import annotations

import re
from pathlib import Path

import reach

README = Path(__file__).resolve().parents[1] / "README.md"


def test_quick_tour_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                       # cal.toml is written here, not in the checkout
    monkeypatch.setenv("SAFEPLAN_CACHE", str(tmp_path / "cache"))
    (tmp_path / "scenarios").symlink_to(README.parent / "scenarios")
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 2
    ns: dict = {}
    exec(compile("\n".join(blocks), str(README), "exec"), ns)
    assert isinstance(ns["occ"], reach.Occupancy)
    assert ns["occ"].times[0] == 0.4                  # the last observation's time
    assert ns["episode"].metrics()["success"] is True   # the paper: the BA-FRS robot reaches its goal
    assert str(ns["plan"].status) in {s.value for s in type(ns["plan"].status)}
    assert (tmp_path / "cal.toml").is_file() and isinstance(ns["online"], reach.OnlinePredictor)
