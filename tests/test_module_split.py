"""The modules split by idea keep their old import paths: every name that `safeplan.plan` and `reach.occupancy`
offered is still there (the same object as in the module that now holds it), each new module imports on its own
in a fresh interpreter (no import-order dependence), the prediction cache keys hash every module the occupancy
code lives in, and `reach` still never imports `safeplan`."""
import ast
import importlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely

import reach
import safeplan
from reach import Occupancy, cache_store

ROOT = Path(__file__).resolve().parent.parent

# the public (and planner-imported private) names of safeplan.plan before the split, with where they live now
PLAN_NAMES = {
    "Plan": "plan_result", "PlanStatus": "plan_result",
    "Problem": "problem", "make_problem": "problem", "_check_polygon": "problem",
    "set_at": "predicted_sets", "truncated_predictions": "predicted_sets",
    "SafetyReport": "trajectory_check", "check_trajectory": "trajectory_check",
    "_signed_window_distance": "trajectory_check",
    "start_overlaps": "start_checks", "overlapped_humans": "start_checks", "overlaps_obstacle": "start_checks",
    "goal_blocked": "start_checks",
    "braking_controls": "plan_building", "build_plan": "plan_building", "braking_plan": "plan_building",
    "Attempt": "planner_base", "Planner": "planner_base",
}
# the methods reach.Occupancy had before the split (public API)
OCCUPANCY_METHODS = ("from_values", "first_edge_time", "replace_sets", "is_truncated_by", "from_disks", "static",
                     "t_start", "t_end", "covers", "at", "contains", "distance", "areas", "buffer", "shifted_time",
                     "union", "bounds", "to_dict", "from_dict")
NEW_MODULES = ["safeplan." + m for m in sorted(set(PLAN_NAMES.values()))] + [
    "reach.occupancy_from_grid", "reach.occupancy_serialisation", "reach.occupancy", "safeplan.plan"]


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT)}


@pytest.mark.parametrize("name", sorted(PLAN_NAMES))
def test_every_old_plan_name_is_importable_from_safeplan_plan(name):
    from safeplan import plan
    home = importlib.import_module(f"safeplan.{PLAN_NAMES[name]}")
    assert getattr(plan, name) is getattr(home, name)
    assert name in plan.__all__


def test_top_level_names_are_the_moved_objects():
    from safeplan.plan_result import Plan, PlanStatus
    from safeplan.planner_base import Planner
    assert safeplan.Plan is Plan and safeplan.PlanStatus is PlanStatus and safeplan.Planner is Planner
    assert reach.Occupancy is Occupancy
    from reach.occupancy import Occupancy as from_module
    assert from_module is Occupancy


@pytest.mark.parametrize("module", NEW_MODULES)
def test_each_module_imports_first_in_a_fresh_interpreter(module):
    code = f"import {module}, safeplan.plan, reach; print(len(safeplan.plan.__all__))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(), check=False)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) == len(PLAN_NAMES)


def test_occupancy_keeps_every_method():
    missing = [m for m in OCCUPANCY_METHODS if not hasattr(Occupancy, m)]
    assert not missing


def test_inherited_constructors_build_occupancies_and_round_trip_exactly():
    """from_values (inherited) against the analytic disk |z| <= r, and to_dict / from_dict bit for bit."""
    grid = reach.Grid([-2.0, -2.0], [2.0, 2.0], [81, 81])
    xx, yy = np.meshgrid(*grid.axes, indexing="ij")
    radii = np.array([0.5, 1.0])
    values = np.stack([np.hypot(xx, yy) - r for r in radii])
    occ = Occupancy.from_values(grid, [0.0, 1.0], values)
    assert type(occ) is Occupancy
    for g, r in zip(occ.sets, radii):
        assert abs(g.area - np.pi * r ** 2) < 0.01 * np.pi * r ** 2
    assert Occupancy.first_edge_time(grid, [0.0, 1.0], values) is None
    back = Occupancy.from_dict(occ.to_dict())
    assert type(back) is Occupancy
    assert all(shapely.equals_exact(a, b, 0.0) for a, b in zip(occ.sets, back.sets))


def _reach_imports(path: Path) -> set:
    """The reach modules (file names) that the module at `path` imports with relative imports, at any depth."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            names.add(node.module.split(".")[0] + ".py")
    return names


def test_cache_keys_hash_every_module_of_the_occupancy_and_cache_code():
    """Every reach module that the cached predictor or the occupancy code runs (imports at any depth) is hashed
    into the cache key, so an edit to any of them rebuilds the tables."""
    reach_dir = ROOT / "reach"
    todo, seen = ["occupancy.py", "cache.py"], set()
    while todo:
        name = todo.pop()
        if name in seen or not (reach_dir / name).is_file():
            continue
        seen.add(name)
        todo.extend(_reach_imports(reach_dir / name))
    # errors.py holds only exception types: it cannot change a set
    missing = sorted(seen - set(cache_store.SOURCES) - {"errors.py"})
    assert not missing, f"modules the occupancy or cache code runs but the cache key does not hash: {missing}"


def test_reach_never_imports_safeplan():
    for path in sorted((ROOT / "reach").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                assert not any(a.name.split(".")[0] == "safeplan" for a in node.names), path
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                assert (node.module or "").split(".")[0] != "safeplan", path


# -- the second split: controls, bayes, metrics, cli, calibration_record -----------------------------------------
# every name these modules defined before the split, with the module that holds it now
SPLIT_NAMES = {
    "reach.controls": {
        "_CHUNK": "reach.cell_densities", "_CellDensities": "reach.cell_densities",
        "_check_delta": "reach.cell_densities", "_check_samples": "reach.cell_densities",
        "GOLDEN": "reach.arc_search", "_golden_max": "reach.arc_search", "_bisect": "reach.arc_search",
        "_brentq": "reach.arc_search", "_peak_candidates": "reach.arc_search", "_hidden_peaks": "reach.arc_search",
        "_root1": "reach.arc_search", "_find_arcs": "reach.controls", "default_samples": "reach.controls",
        "allowed_arcs": "reach.controls", "allowed_arcs_many": "reach.controls",
    },
    "reach.bayes": {
        "_advect": "reach.bayes_kernels", "_splat_points": "reach.bayes_kernels",
        "mass_threshold": "reach.smallest_mass_set", "BayesPredictor": "reach.bayes", "LOST_MASS_TOL": "reach.bayes",
        "SPLAT_SPREAD": "reach.bayes", "_TIME_TOL": "reach.bayes",
    },
    "safeplan.metrics": {
        "robot_positions_at": "safeplan.metrics_proximity", "_interp": "safeplan.metrics_proximity",
        "relative_motion": "safeplan.metrics_proximity", "_present_at": "safeplan.metrics_proximity",
        "_segment_min": "safeplan.metrics_proximity", "min_distance": "safeplan.metrics_proximity",
        "first_time_within": "safeplan.metrics_proximity", "time_within": "safeplan.metrics_proximity",
        "GOAL_SLACK": "safeplan.metrics_path", "path_length": "safeplan.metrics_path", "jerk": "safeplan.metrics_path",
        "resampled_positions": "safeplan.metrics_path", "goal_time": "safeplan.metrics_path",
        "coverage_pairs": "safeplan.metrics_prediction", "coverage": "safeplan.metrics_prediction",
        "conservativeness": "safeplan.metrics_prediction", "CONTACT_SLACK": "safeplan.metrics",
        "summary": "safeplan.metrics", "METRICS": "safeplan.metrics", "compute_metrics": "safeplan.metrics",
        "_finite": "safeplan.metrics", "_format_cell": "safeplan.metrics", "_markdown": "safeplan.metrics",
        "format_table": "safeplan.metrics", "transpose_table": "safeplan.metrics",
    },
    "safeplan.cli": {
        "_say": "safeplan.cli_common", "_jsonable_metrics": "safeplan.cli_common", "_figures": "safeplan.cli_common",
        "EPILOG_RUN": "safeplan.cli_run", "cmd_run": "safeplan.cli_run",
        "EPILOG_COMPARE": "safeplan.cli_compare", "_aggregate": "safeplan.cli_compare",
        "compare_sweep": "safeplan.cli_compare", "cmd_compare": "safeplan.cli_compare",
        "DEMO_TEXT": "safeplan.cli_demo", "demo_findings": "safeplan.cli_demo", "cmd_demo": "safeplan.cli_demo",
        "cmd_list": "safeplan.cli_files", "_is_sweep_file": "safeplan.cli_files", "cmd_check": "safeplan.cli_files",
        "build_parser": "safeplan.cli", "main": "safeplan.cli", "MANIFEST": "safeplan.output_files",
        "CLIError": "safeplan.output_files", "OutputDir": "safeplan.output_files",
    },
    "reach.calibration_record": {
        "Calibration": "reach.calibration_record", "_is_number": "reach.calibration_file",
        "_group_keys": "reach.calibration_file", "_toml_value": "reach.calibration_file",
        "_to_toml": "reach.calibration_file",
    },
}
SPLIT_MODULES = sorted({m for names in SPLIT_NAMES.values() for m in names.values()} | set(SPLIT_NAMES))
MAX_LINES = 400


@pytest.mark.parametrize("old, name", [(old, n) for old, names in SPLIT_NAMES.items() for n in sorted(names)])
def test_every_name_of_a_split_module_is_importable_from_its_old_path(old, name):
    home = importlib.import_module(SPLIT_NAMES[old][name])
    assert getattr(importlib.import_module(old), name) is getattr(home, name)


def test_the_split_modules_public_names_are_still_at_the_top_level():
    from reach import bayes, calibration_record, controls
    from safeplan import cli, metrics
    assert reach.allowed_arcs is controls.allowed_arcs and reach.allowed_arcs_many is controls.allowed_arcs_many
    assert reach.BayesPredictor is bayes.BayesPredictor and reach.mass_threshold is bayes.mass_threshold
    assert reach.Calibration is calibration_record.Calibration
    assert safeplan.compute_metrics is metrics.compute_metrics and safeplan.coverage is metrics.coverage
    assert safeplan.conservativeness is metrics.conservativeness
    from safeplan.__main__ import main
    assert main is cli.main


@pytest.mark.parametrize("module", SPLIT_MODULES)
def test_each_split_module_stays_under_the_line_limit(module):
    path = Path(importlib.import_module(module).__file__)
    n = len(path.read_text().splitlines())
    assert n <= MAX_LINES, f"{path.name} has {n} lines"


@pytest.mark.parametrize("module", [m for m in SPLIT_MODULES if m not in SPLIT_NAMES])
def test_each_new_module_of_the_second_split_imports_first_in_a_fresh_interpreter(module):
    old = next(o for o, names in SPLIT_NAMES.items() if module in names.values())
    code = f"import {module}, {old}; print(sorted(n for n in {sorted(SPLIT_NAMES[old])!r} if hasattr({old}, n)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(), check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == repr(sorted(SPLIT_NAMES[old]))


def test_the_moved_bayes_kernels_conserve_mass_and_match_the_bilinear_weights():
    """Independent truth for the moved kernels: a mass moved by (0.25, 0.5) cells splits over four cells with the
    bilinear weights (0.75 * 0.5, ...), and nothing is lost inside the grid; a point splatted at a node lands
    whole on it."""
    from reach.bayes import _advect, _splat_points
    mass = np.zeros((5, 5))
    mass[2, 2] = 1.0
    weights = np.ones((5, 5, 1))
    out = np.empty((5, 5))
    lost = _advect(mass, weights, np.array([0]), np.array([0]), np.array([0.25]), np.array([0.5]), out)
    assert lost == 0.0 and out.sum() == pytest.approx(1.0)
    assert out[2, 2] == pytest.approx(0.75 * 0.5) and out[3, 2] == pytest.approx(0.25 * 0.5)
    assert out[2, 3] == pytest.approx(0.75 * 0.5) and out[3, 3] == pytest.approx(0.25 * 0.5)
    grid = np.zeros((4, 4))
    _splat_points(np.array([1.0]), np.array([2.0]), np.array([0.7]), 0.0, 0.0, 1.0, 1.0, grid)
    assert grid[1, 2] == pytest.approx(0.7) and grid.sum() == pytest.approx(0.7)
