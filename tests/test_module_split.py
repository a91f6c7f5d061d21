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
