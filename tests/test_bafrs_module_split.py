"""`reach.bafrs`, split by idea, keeps its old import paths: every name it offered is still importable from it (the
same object as in the module that now holds it), the predictor keeps every method (defined where the split put
it), each new module imports on its own in a fresh interpreter, and the moved helpers still compute what their
docstrings say (checked against closed forms)."""
import importlib
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import reach
from reach import bafrs

ROOT = Path(__file__).resolve().parent.parent

# the names reach.bafrs defined or re-exported before the split, with the module that holds them now
BAFRS_NAMES = {
    "_check_times": "bafrs_inputs", "_check_position": "bafrs_inputs", "_non_negative": "bafrs_inputs",
    "check_initial_radius": "bafrs_window", "window_axis": "bafrs_window",
    "DEFAULT_BAND_XY": "bafrs_defaults", "DEFAULT_BAND_XY_EDGES": "bafrs_defaults",
    "DEFAULT_BAND_BELIEF": "bafrs_defaults", "DEFAULT_BAND_BELIEF_EDGES": "bafrs_defaults",
    "UNIFORM_BAND": "bafrs_defaults", "UNIFORM_BAND_EDGES": "bafrs_defaults",
    "default_band_settings": "bafrs_defaults",
    "VALUE_CAP_CELLS": "bafrs_initial_values",
    "BAFRSPredictor": "bafrs", "BAFRSSystem": "bafrs_system",
    "BELIEF_ESTIMATES": "belief_resolution", "BELIEF_LAG_RATE": "belief_resolution",
    "belief_allowance": "belief_resolution", "halved_allowance": "belief_resolution",
    "halved_belief_grid": "belief_resolution",
    "validate_belief_vector": "beliefs", "GridError": "errors", "ModelError": "errors", "ReachWarning": "errors",
    "Grid": "grid", "check_memory": "grid", "solve_bytes": "grid", "circumscribed_disk": "circumscribed",
    "grown": "circumscribed", "grown_simplified": "circumscribed", "apply_edge_policy": "grid_edges",
    "check_on_edge": "grid_edges", "window_pad": "grid_edges", "Occupancy": "occupancy", "Predictor": "predictor",
    "clip_to_reach": "reach_disk", "Settings": "solver", "default_margin": "solver", "solve": "solver",
}
# the methods of BAFRSPredictor before the split, with the class that defines them now
METHODS = {"grid_for": "BAFRSPredictor", "system_for": "BAFRSPredictor", "solve": "BAFRSPredictor",
           "predict": "BAFRSPredictor", "initial_values": "BAFRSInitialValues", "value_cap": "BAFRSInitialValues",
           "belief_margins": "BAFRSBeliefMargins"}
NEW_MODULES = ["reach.bafrs_inputs", "reach.bafrs_window", "reach.bafrs_defaults", "reach.bafrs_initial_values",
               "reach.bafrs_belief_margins", "reach.bafrs"]


@pytest.mark.parametrize("name", sorted(BAFRS_NAMES))
def test_every_old_bafrs_name_is_importable_from_reach_bafrs(name):
    home = importlib.import_module(f"reach.{BAFRS_NAMES[name]}")
    assert getattr(bafrs, name) is getattr(home, name)


def test_top_level_names_are_the_predictor_and_system():
    assert reach.BAFRSPredictor is bafrs.BAFRSPredictor and reach.BAFRSSystem is bafrs.BAFRSSystem


@pytest.mark.parametrize("method", sorted(METHODS))
def test_predictor_keeps_every_method_where_the_split_put_it(method):
    owner = next(c for c in reach.BAFRSPredictor.__mro__ if method in vars(c))
    assert owner.__name__ == METHODS[method]
    assert owner.__dict__[method].__doc__


@pytest.mark.parametrize("module", NEW_MODULES)
def test_each_bafrs_module_imports_first_in_a_fresh_interpreter(module):
    code = f"import {module}, reach.bafrs; print(reach.bafrs.BAFRSPredictor.value_cap.__qualname__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "BAFRSInitialValues.value_cap"


def test_bafrs_modules_hold_one_idea_each_in_a_few_hundred_lines():
    for path in sorted((ROOT / "reach").glob("bafrs*.py")):
        assert len(path.read_text().splitlines()) <= 400, path


def test_window_axis_snaps_to_the_lattice_and_covers_the_interval():
    """The axis [lo, hi] is made of multiples of the cell, covers [c - w, c + w] and is no wider than needed."""
    for center, half, cell in ((0.37, 1.2, 0.1), (-3.05, 0.5, 0.25), (12.0, 2.0, 0.2)):
        lo, hi, n = bafrs.window_axis(center, half, cell)
        assert lo <= center - half + 1e-12 and hi >= center + half - 1e-12
        assert lo > center - half - cell and hi < center + half + cell
        assert abs(lo / cell - round(lo / cell)) < 1e-9 and abs(hi / cell - round(hi / cell)) < 1e-9
        assert n == round((hi - lo) / cell) + 1


def test_check_initial_radius_at_half_the_cell_diagonal():
    cell = 0.2
    bafrs.check_initial_radius(cell * math.sqrt(2.0) / 2.0, cell)
    with pytest.raises(reach.ModelError, match="r0 = 0.14"):
        bafrs.check_initial_radius(0.14, cell)


def test_default_band_settings_one_entry_per_axis():
    s = bafrs.default_band_settings(2)
    assert s["band"] == (7, 7, 10, 10) and s["band_edges"] == ("extrapolate",) * 2 + ("freeze",) * 2
    assert s["band_rebuild"] == "front" and s["step_rate"] == "band"


@pytest.mark.parametrize("bad", [-1.0, float("nan"), True, "x", [1.0]])
def test_non_negative_names_the_value(bad):
    with pytest.raises(reach.ModelError, match="belief_margin must be a non-negative number"):
        bafrs._non_negative("belief_margin", bad, "m")


def test_initial_values_are_the_disk_times_the_grown_belief_box():
    """The initial values against the closed form: max(|x - p| - r0, scaled distance to the belief box grown by
    half a belief cell), capped at VALUE_CAP_CELLS cells."""
    human = reach.RationalIrrationalHuman(goal=(5.0, 0.0), speed=1.0)
    pred = reach.BAFRSPredictor(human, delta=0.1, r0=0.3, belief_halfwidth=0.1)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (41, 41, 11))
    v = pred.initial_values(grid, (0.0, 0.0), np.array([0.5, 0.5]))
    x, y, p = np.meshgrid(*grid.axes, indexing="ij")
    disk = np.hypot(x, y) - 0.3
    lo, hi = 0.4 - 0.05, 0.6 + 0.05  # the box [b - w, b + w] grown by half a belief cell (0.1)
    box = np.maximum(lo - p, p - hi) * (0.1 / 0.1)  # one belief cell to one position cell
    expected = np.minimum(np.maximum(disk, box), bafrs.VALUE_CAP_CELLS * 0.1)
    inside = (np.abs(disk) > 1e-9) & (np.abs(box) > 1e-9)  # away from the kinks of the distances
    assert np.allclose(v[inside], expected[inside], atol=1e-9)
    assert pred.value_cap(grid) == pytest.approx(3.2)
