"""Scenario files: finding them (a path or a shipped name), listing the shipped ones, and loading one."""
from __future__ import annotations

from pathlib import Path

from ..config import read_toml
from ..errors import ScenarioError
from .read import scenario_from_dict
from .spec import Scenario

#: The shipped scenarios: `safeplan/scenarios/` inside the installed package (package data; in a checkout the
#: top-level `scenarios/` is a link to it).
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
DEFAULT_SCENARIO = "misspecified_goal"


def load_scenario(path) -> Scenario:
    """Read and validate a scenario: a TOML file path, or the name of a shipped one (see `find_scenario`).

    Raises `ScenarioError` naming the file (and the line, for text that is not UTF-8 or not TOML; the key,
    for a value that is wrong). The predictor and planner options are checked when they are built; see
    `check_scenario` for the full check of `safeplan check`.
    """
    p = find_scenario(path)
    data = read_toml(p, ScenarioError, "scenario")
    return scenario_from_dict(data, source=str(p), base=p.parent, default_name=p.stem)


def find_scenario(name_or_path) -> Path:
    """A scenario file: an existing path, or a shipped scenario's name (with or without .toml) in SCENARIO_DIR.

    Raises `ScenarioError` for a directory, or when there is no such file (listing the shipped scenarios)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    if p.is_dir():
        raise ScenarioError(f"{p}: is a directory, not a scenario file (give the path of a .toml file, or the "
                            f"name of a shipped scenario: {', '.join(list_scenarios()) or 'none found'})")
    for cand in (p.with_suffix(".toml") if p.suffix != ".toml" else p,
                 SCENARIO_DIR / p.name, SCENARIO_DIR / (p.name + ".toml")):
        if cand.is_file():
            return cand
    shipped = ", ".join(list_scenarios()) or "none found"
    raise ScenarioError(f"{name_or_path}: no such scenario file (shipped scenarios in {SCENARIO_DIR}: {shipped})")


def list_scenarios() -> list:
    """Names of the shipped scenarios."""
    if not SCENARIO_DIR.is_dir():
        return []
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
