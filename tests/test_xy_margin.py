"""The xy margin of the BA-FRS (reach.xy_margin): the one-cell margin, the shared margin (the larger of the cell
margin and a fraction of a cell plus the belief allowance), the predictor's option and its errors, and a
calibration file keeping the margin it was fitted with."""
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

import reach
from reach.calibration_kinds import PREDICTORS
from reach.xy_margin import XY_MARGINS, XY_SHARED_CELLS, belief_buffers, xy_margin

CALIBRATIONS = Path(__file__).resolve().parent.parent / "safeplan" / "sweeps" / "calibrations"
TIMES = np.linspace(0.0, 1.2, 13)


def grid(cell):
    return reach.Grid((-1.0, -2.0, 0.0), (-1.0 + 20 * cell, -2.0 + 30 * cell, 1.0), (21, 31, 41))


@pytest.mark.parametrize("cell", [0.05, 0.1, 0.25])
def test_the_margins_in_cells(cell):
    g = grid(cell)
    assert xy_margin(g, "set", "cell") == pytest.approx(cell)
    assert xy_margin(g, "tube", "cell") == pytest.approx(0.5 * cell)
    assert xy_margin(g, "set", "cell") == reach.default_margin(g, (0, 1), "set")
    assert xy_margin(g, "set", "shared") == pytest.approx(XY_SHARED_CELLS["set"] * cell)
    assert xy_margin(g, "set", "shared") < xy_margin(g, "set", "cell")
    assert xy_margin(g, "tube", "shared") == xy_margin(g, "tube", "cell")   # tube: no sharing (the study)


@settings(max_examples=60, deadline=None)
@given(cell=st.floats(0.02, 0.5), mode=st.sampled_from(["set", "tube"]),
       allowance=st.lists(st.floats(0.0, 2.0), min_size=1, max_size=20))
def test_the_shared_buffer_is_the_larger_of_the_cell_margin_and_fraction_plus_allowance(cell, mode, allowance):
    g = grid(cell)
    cm = (1.0 if mode == "set" else 0.5) * cell      # the one-cell margin, written out
    total = xy_margin(g, mode, "shared") + belief_buffers(g, mode, "shared", allowance)
    expected = np.maximum(cm, min(XY_SHARED_CELLS[mode] * cell, cm) + np.asarray(allowance))
    np.testing.assert_allclose(total, expected, rtol=1e-12, atol=1e-15)
    assert np.all(total >= cm - 1e-15)                    # never below the one-cell margin
    cell_total = xy_margin(g, mode, "cell") + belief_buffers(g, mode, "cell", allowance)
    np.testing.assert_allclose(cell_total, cm + np.asarray(allowance), rtol=1e-12)
    assert np.all(total <= cell_total + 1e-15)            # never above the cell margin's buffer


def test_bad_names_get_our_errors():
    with pytest.raises(reach.ModelError, match="xy_margin must be one of cell, shared, got 'half'"):
        xy_margin(grid(0.1), "set", "half")
    with pytest.raises(reach.SettingsError, match="unknown mode 'box'"):
        xy_margin(grid(0.1), "box", "shared")
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    with pytest.raises(reach.ModelError, match="xy_margin must be one of"):
        reach.BAFRSPredictor(human, delta=0.2, xy_margin=1)
    assert set(XY_MARGINS) == {"cell", "shared"}


@pytest.fixture(scope="module")
def tight_human():
    return reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6, sigma=np.pi / 5)


def test_without_a_belief_allowance_shared_is_the_cell_margin(tight_human):
    """belief_margin=0: the shared buffer is the cell margin at every time: both occupancies hold the raw set grown
    by one cell (0.1 m, shapely's own buffer) and agree to the polygons' approximation (0.5 % of the area)."""
    occ, raw = {}, None
    for kind in XY_MARGINS:
        pred = reach.BAFRSPredictor(tight_human, delta=0.15, belief_margin=0.0, xy_margin=kind, clip=False)
        occ[kind] = pred.predict((0.0, 0.0), (0.7, 0.3), TIMES)
        raw = reach.Occupancy.from_values(pred.last_solution.grid, TIMES, pred.last_solution.values, margin=0.0)
    for k in range(len(TIMES)):
        exact = raw.sets[k].buffer(0.1, quad_segs=64)
        a, b = occ["cell"].sets[k], occ["shared"].sets[k]
        assert exact.difference(a).area <= 1e-6 * exact.area and exact.difference(b).area <= 1e-6 * exact.area
        assert a.symmetric_difference(b).area <= 5e-3 * a.area


def test_shared_grows_each_set_by_the_larger_of_the_two_buffers(tight_human):
    """The shared occupancy is the raw set grown by max(cell, 0.3 cell + allowance), clipped: checked against a
    construction of that buffer with shapely alone on the predictor's own raw sets."""
    former = {"belief_cells": 41, "belief_estimate": "bound"}   # the grid and allowance the margin was measured on
    pred = reach.BAFRSPredictor(tight_human, delta=0.15, xy_margin="shared", **former)
    occ = pred.predict((0.0, 0.0), (0.7, 0.3), TIMES)
    sol = pred.last_solution
    raw = reach.Occupancy.from_values(sol.grid, TIMES, sol.values, margin=0.0)
    for k in (3, 8, 12):
        buf = max(0.1, 0.03 + float(pred.last_belief_margins[k]))
        exact = raw.sets[k].buffer(buf, quad_segs=64).intersection(shapely.Point(0, 0).buffer(0.1 + 0.6 * TIMES[k],
                                                                                              quad_segs=256))
        assert exact.difference(occ.sets[k]).area <= 1e-3 * exact.area, TIMES[k]
        assert occ.sets[k].area <= 1.01 * exact.area
    assert pred.last_belief_margins[-1] > 0.07     # the bound at 1.2 s: the shared margin's saving is real
    cell = reach.BAFRSPredictor(tight_human, delta=0.15, **former).predict((0.0, 0.0), (0.7, 0.3), TIMES)
    assert occ.sets[-1].area < 0.95 * cell.sets[-1].area


def test_a_calibration_file_keeps_the_margin_it_was_fitted_with(tmp_path, monkeypatch):
    """A shipped file records no xy_margin: it loads with the one-cell margin even when the predictor's default
    is another; a file that records "shared" gets it, through a save / load round trip."""
    d = reach.BAFRSPredictor.__init__.__defaults__
    assert d[-1] == "cell"
    monkeypatch.setattr(reach.BAFRSPredictor.__init__, "__defaults__", d[:-1] + ("shared",))
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    assert reach.BAFRSPredictor(human, delta=0.2).xy_margin == "shared"       # the default did change
    path = CALIBRATIONS / "bafrs-biwi_eth.toml"
    assert "xy_margin" not in path.read_text()
    cal = reach.Calibration.load(path)
    assert cal.factory()(cal.model()).xy_margin == "cell"
    band = reach.Calibration.load(CALIBRATIONS / "bafrs-band-biwi_eth.toml")
    assert PREDICTORS[band.predictor][1]["xy_margin"] == "cell"
    shared = reach.Calibration(**{**cal.to_dict(), "prior": tuple(cal.prior),
                                  "options": {**cal.options, "xy_margin": "shared"}})
    back = reach.Calibration.load(shared.save(tmp_path / "shared.toml"))
    assert back.options["xy_margin"] == "shared"
    assert back.factory()(back.model()).xy_margin == "shared"
