"""The halved-resolution belief allowance (`reach.belief_resolution.halved_allowance`, `belief_estimate="least"`).

The allowance is a first-order Richardson estimate from a second solve at half the belief resolution. Checked here:
its closed form on disks whose gap is known, the halved grid, that it contains a finer reference (grid refinement,
the independent truth), that it shrinks with the actual lag (small where the lag is small, unlike the worst-model
bound) and that the bound stays selectable.
"""
from __future__ import annotations

import numpy as np
import pytest
import shapely

import reach
from reach.belief_resolution import (
    HALVED_MIN_CELLS,
    HALVED_SAFETY,
    belief_allowance,
    halved_allowance,
    halved_belief_grid,
    sticks_out,
)

ORIGIN = np.zeros(2)
TIMES = np.linspace(0.0, 1.5, 7)


def disk(r):
    return shapely.Point(0.0, 0.0).buffer(r, quad_segs=64)


def test_sticks_out_of_concentric_disks():
    assert abs(sticks_out(disk(1.3), disk(1.0)) - 0.3) < 1e-3
    assert sticks_out(disk(1.0), disk(1.3)) == 0.0
    assert sticks_out(shapely.Polygon(), disk(1.0)) == 0.0
    assert sticks_out(disk(1.0), shapely.Polygon()) == float("inf")


def test_halved_allowance_closed_form():
    # the finer sets reach 0.02 t beyond the coarser ones: with spacing ratio 2 the estimated lag is the gap
    t = np.array([0.0, 0.5, 1.0, 1.5])
    fine = [disk(0.1 + 0.6 * s + 0.02 * s) for s in t]
    coarse = [disk(0.1 + 0.6 * s) for s in t]
    got = halved_allowance(fine, coarse, 2.0, fallback=9.0)
    np.testing.assert_allclose(got, HALVED_SAFETY * 0.02 * t, atol=2e-4)
    # a spacing ratio of 3 halves the estimate (first order: D = (r - 1) L)
    np.testing.assert_allclose(halved_allowance(fine, coarse, 3.0, 9.0, safety=1.0), 0.01 * t, atol=1e-4)


def test_halved_allowance_is_a_running_maximum_with_a_fallback():
    fine = [disk(0.1), disk(0.5), disk(0.5), disk(0.6)]
    coarse = [disk(0.05), disk(0.4), disk(0.5), shapely.Polygon()]
    got = halved_allowance(fine, coarse, 2.0, fallback=np.array([0.0, 1.0, 2.0, 0.7]), safety=1.0)
    np.testing.assert_allclose(got, [0.0, 0.1, 0.1, 0.7], atol=1e-3)   # the lag never shrinks; coarse empty: 0.7


def test_halved_belief_grid():
    grid = reach.Grid((-1.0, -1.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0), (21, 21, 41, 31))
    coarse, ratio = halved_belief_grid(grid)
    assert coarse.shape == (21, 21, 21, 16) and coarse.lo == grid.lo and coarse.hi == grid.hi
    assert ratio == 2.0
    odd = halved_belief_grid(reach.Grid((0, 0, 0), (1, 1, 1), (5, 5, 24)))[0]   # 23 intervals -> 11 of 1/11
    assert odd.shape[2] == 12 and abs(halved_belief_grid(reach.Grid((0, 0, 0), (1, 1, 1), (5, 5, 24)))[1]
                                      - 23 / 11) < 1e-12
    assert halved_belief_grid(reach.Grid((0, 0, 0), (1, 1, 1), (5, 5, 2 * HALVED_MIN_CELLS - 2))) is None


def observed(prior_cells=41, **kw):
    human = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=0.0)
    return reach.BAFRSPredictor(human, delta=0.1, cell=0.25, belief_cells=prior_cells, r0=0.2, **kw)


TIGHT_TIMES = np.linspace(0.0, 1.2, 7)


def two_goal(belief_cells=41, **kw):
    """The tightness case (tests/test_tightness.py) on the 0.1 m window with 41 belief cells (None: the default)."""
    human = reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6, sigma=np.pi / 5)
    return reach.BAFRSPredictor(human, delta=0.15, belief_cells=belief_cells, **kw)


@pytest.fixture(scope="module")
def two_goal_case():
    """"least", the bound (the former default on 41 cells) and the raw sets on 161 belief cells with the interval
    +-0.1 (the reference)."""
    belief = (0.7, 0.3)
    default, bound = two_goal(belief_estimate="least"), two_goal(belief_estimate="bound")
    occ, bound_occ = default.predict(ORIGIN, belief, TIGHT_TIMES), bound.predict(ORIGIN, belief, TIGHT_TIMES)
    ref = two_goal(161, belief_halfwidth=0.1, margin=0.0)
    ref.predict(ORIGIN, belief, TIGHT_TIMES)
    sol = ref.last_solution
    ref_sets = reach.clip_to_reach(reach.Occupancy.from_values(sol.grid, TIGHT_TIMES, sol.values), ORIGIN, ref.r0,
                                   0.6).sets
    return default, occ, bound, bound_occ, ref_sets


def test_the_halved_allowance_holds_the_finer_reference(two_goal_case):
    _, occ, _, _, ref = two_goal_case
    for k in range(1, len(TIGHT_TIMES)):
        assert sticks_out(ref[k], occ.sets[k]) <= 1e-6, f"t = {TIGHT_TIMES[k]}"


def test_the_default_belief_grid_holds_the_finer_reference(two_goal_case):
    """The default for two hypotheses (61 belief cells, "least": 0.049 m at 1.2 s) against the 161-cell reference."""
    ref = two_goal_case[4]
    pred = two_goal(None)
    occ = pred.predict(ORIGIN, (0.7, 0.3), TIGHT_TIMES)
    assert (pred.belief_cells, pred.belief_estimate) == (61, "least")
    assert pred.last_belief_margins[-1] < 0.7 * belief_allowance(0.6, TIGHT_TIMES, 1 / 60)[-1]
    for k in range(1, len(TIGHT_TIMES)):
        assert sticks_out(ref[k], occ.sets[k]) <= 1e-6, f"t = {TIGHT_TIMES[k]}"


def test_the_halved_allowance_shrinks_with_the_lag(two_goal_case):
    # the lag of this case is small (under 0.01 m at 1.2 s): the estimate is below the worst-model bound, and so
    # is the set
    default, occ, bound, bound_occ, _ = two_goal_case
    np.testing.assert_allclose(bound.last_belief_margins, belief_allowance(0.6, TIGHT_TIMES, 1 / 40))
    assert default.last_belief_margins[-1] < 0.85 * bound.last_belief_margins[-1]
    assert np.all(np.diff(default.last_belief_margins) >= 0) and default.last_belief_margins[0] == 0.0
    assert occ.sets[-1].area < 0.985 * bound_occ.sets[-1].area


def test_a_coarse_belief_grid_uses_the_bound():
    pred = observed(2 * HALVED_MIN_CELLS - 3, belief_estimate="halved")
    pred.predict(ORIGIN, (0.5, 0.5), TIMES)
    np.testing.assert_allclose(pred.last_belief_margins,
                               belief_allowance(1.0, TIMES, 1 / (2 * HALVED_MIN_CELLS - 4)))


def test_a_belief_that_does_not_move_needs_no_allowance():
    pred = observed(gamma=0.0, belief_estimate="least")
    pred.predict(ORIGIN, (0.5, 0.5), TIMES)
    assert np.all(pred.last_belief_margins == 0.0)


def test_the_halved_estimate_needs_the_raw_sets():
    pred = observed(belief_estimate="halved")
    with pytest.raises(reach.ModelError, match="raw sets"):
        pred.belief_margins(pred.grid_for(ORIGIN, 1.5), TIMES)


@pytest.mark.parametrize("value", ["richardson", "", "Least", 2])
def test_bad_belief_estimate_is_a_model_error(value):
    with pytest.raises(reach.ModelError, match="belief_estimate"):
        observed(belief_estimate=value)


def test_the_default_belief_grid_depends_on_the_number_of_hypotheses():
    """Two hypotheses: 61 belief cells and "least" (a halved solve on 31 cells); three or more: 41 cells per
    axis (41^(K-1) belief points per xy cell) and the bound; a fixed grid's own belief points set the band."""
    two = reach.BAFRSPredictor(reach.RationalIrrationalHuman(sigma=0.3, speed=1.0), delta=0.1)
    assert (two.belief_cells, two.belief_estimate, two.settings.band) == (61, "least", (7, 7, 15))
    assert two.grid_for(ORIGIN, 1.5).shape[2] == 61
    assert halved_belief_grid(two.grid_for(ORIGIN, 1.5))[0].shape[2] == 31
    three = reach.BAFRSPredictor(reach.GoalDirectedHuman(goals=[(2, 2), (2, -2), (3, 0)], speed=0.6, sigma=0.8),
                                 delta=0.1)
    assert (three.belief_cells, three.belief_estimate, three.settings.band) == (41, "bound", (7, 7, 10, 10))
    assert three.grid_for(ORIGIN, 1.5).shape[2:] == (41, 41)
    paper = reach.BAFRSPredictor(reach.RationalIrrationalHuman(sigma=0.3, speed=1.0), delta=0.1,
                                 grid=reach.Grid((-4, -4, 0), (4, 4, 1), (81, 81, 41)))
    assert paper.settings.band == (7, 7, 10) and paper.belief_estimate == "least"
    explicit = observed(21, belief_estimate=None)
    assert (explicit.belief_cells, explicit.belief_estimate, explicit.settings.band) == (21, "least", (7, 7, 10))
