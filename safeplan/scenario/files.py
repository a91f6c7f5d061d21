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
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or os.PathLike
        A TOML file path, or the name of a shipped scenario (with or without .toml; see `find_scenario` and
        `list_scenarios`).

    Returns
    -------
    Scenario
        The validated, frozen scenario; relative paths in it (replay tracks, calibration) are resolved against
        the file's folder.

    Raises
    ------
    ScenarioError
        Naming the file (and the line, for text that is not UTF-8 or not TOML; the key, for a value that is
        wrong), or when there is no such file.

    Notes
    -----
    The predictor and planner options are checked when they are built; see `check_scenario` for the full
    check of `safeplan check`.
    """
    p = find_scenario(path)
    data = read_toml(p, ScenarioError, "scenario")
    return scenario_from_dict(data, source=str(p), base=p.parent, default_name=p.stem)


def find_scenario(name_or_path) -> Path:
    """Find a scenario file.

    Parameters
    ----------
    name_or_path : str or os.PathLike
        An existing path, or a shipped scenario's name (with or without .toml) in SCENARIO_DIR.

    Returns
    -------
    pathlib.Path
        The file.

    Raises
    ------
    ScenarioError
        For a directory, or when there is no such file (listing the shipped scenarios).
    """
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
    """Names of the shipped scenarios.

    Returns
    -------
    list of str
        The file names without .toml in SCENARIO_DIR, sorted; [] when the folder is missing.
    """
    if not SCENARIO_DIR.is_dir():
        return []
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
