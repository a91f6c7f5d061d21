"""The narrow band's extrapolated edges: the slope beyond a band's end is limited by the step inside the band, so an
end where values come in from outside the band (an inflow end) cannot feed on its own step.

Beyond each end of a run of band cells, `reach.narrowband.extrapolate_band_edges` writes e + k slope. With the end's
own step |e - f| as the slope, an inflow end (its value is set by the cells beyond it) fed back on itself as the
grid's ghost layers did (tests/test_bafrs_inflow_edge.py): on the misspecified-goal case at δ = 0.3 (0.1 m cells, 21
belief cells, 3 s) the steps at the band's ends grew from 1 to 216 m/m, the band's values reached 66 m (the initial
values are at most 3.2 m, and the exact solution keeps that bound: V is constant along the characteristics of a
Hamiltonian homogeneous of degree one), and next to the full grid's front the band's values were up to 3.4 cells
above the full grid's (a smaller set, the dangerous side). The slope is now at most `BAND_SLOPE_RATIO` times the next
step inside the band. The full-grid solve (band=None, active_box=False) is the independent reference.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reach
from reach.narrowband import BAND_SLOPE_RATIO, Band
from reach.schemes import GHOST, GHOST_SLOPE_RATIO


def _line_band(values, mark):
    """A 1 x n grid holding `values` with the band cells `mark` (bool, n): (padded array, strides, band)."""
    n = len(values)
    padded = np.zeros((1 + 2 * GHOST, n + 2 * GHOST))
    padded[GHOST, GHOST:GHOST + n] = values
    strides = np.array([s // 8 for s in padded.strides], dtype=np.int64)
    band = Band((1, n), (False, False), (4, 4))
    band.rebuild(padded.reshape(-1), strides, np.zeros(2, dtype=np.int64), np.array([1, n], dtype=np.int64))
    band.mark[:n] = mark
    band._edges = None
    return padded, strides, band


def test_slope_beyond_a_jump_at_the_band_end_is_limited_by_the_interior_step():
    """A run whose end cell jumped (9 after steps of 0.5, as at a self-feeding inflow end): the cells beyond it
    continue BAND_SLOPE_RATIO times the interior step, not the jump, on both sides and for either sign; a linear
    run, and a run whose step changes by less than the ratio, are continued with the end's own step; a run of two
    cells (no second step inside) keeps the end's step."""
    assert BAND_SLOPE_RATIO == GHOST_SLOPE_RATIO == 2.0
    k = np.arange(1, GHOST + 1)
    mark = np.zeros(16, dtype=bool)
    mark[4:12] = True
    cases = (  # run values (cells 4..11), wanted beyond the start (cells 3, 2, 1), beyond the end (12, 13, 14)
        ([9.0, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 20.0], 9.0 + 2 * 0.5 * k, 20.0 + 2 * 0.5 * k),
        ([-9.0, -1.0, -1.5, -2.0, -2.5, -3.0, -3.5, -20.0], -9.0 - 2 * 0.5 * k, -20.0 - 2 * 0.5 * k),
        (list(np.linspace(1.0, 4.5, 8)), 1.0 + 0.5 * k, 4.5 + 0.5 * k),
        ([1.9, 1.0, 0.5, 0.2, 0.4, 0.6, 1.1, 2.0], 1.9 + 0.9 * k, 2.0 + 0.9 * k),
    )
    for run, want_lo, want_hi in cases:
        values = np.zeros(16)
        values[4:12] = run
        padded, strides, band = _line_band(values, mark)
        band.extrapolate(padded.reshape(-1), strides, np.array([False, True]))
        line = padded[GHOST, GHOST:GHOST + 16]
        np.testing.assert_allclose(line[[3, 2, 1]], want_lo)
        np.testing.assert_allclose(line[12:15], want_hi)
        np.testing.assert_array_equal(line[4:12], run)  # the band itself is untouched
    values = np.zeros(16)
    values[[6, 7]] = [1.0, 5.0]
    two = np.zeros(16, dtype=bool)
    two[6:8] = True
    padded, strides, band = _line_band(values, two)
    band.extrapolate(padded.reshape(-1), strides, np.array([False, True]))
    line = padded[GHOST, GHOST:GHOST + 16]
    np.testing.assert_allclose(line[[5, 4, 3]], 1.0 + 4.0 * k)
    np.testing.assert_allclose(line[8:11], 5.0 + 4.0 * k)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-5.0, 5.0, allow_nan=False), min_size=3, max_size=10), st.integers(0, 3),
       st.integers(0, 3))
def test_extrapolated_cells_keep_the_sign_and_follow_the_interior_step(run, before, after):
    """Any run of band cells: the cells written beyond each end keep the end's sign (no zero crossing), move away
    from zero by equal steps, and that step is at most the end's own step and at most BAND_SLOPE_RATIO times the
    next step inside; where the end's step is within the ratio of the next one, it is the end's own step."""
    run = np.array(run)
    n = before + len(run) + after + 2 * GHOST
    lo = GHOST + before
    values = np.zeros(n)
    values[lo:lo + len(run)] = run
    mark = np.zeros(n, dtype=bool)
    mark[lo:lo + len(run)] = True
    padded, strides, band = _line_band(values, mark)
    band.extrapolate(padded.reshape(-1), strides, np.array([False, True]))
    line = padded[GHOST, GHOST:GHOST + n]
    for e, f, g, beyond in ((run[0], run[1], run[2], line[lo - 1:lo - GHOST - 1:-1]),
                            (run[-1], run[-2], run[-3], line[lo + len(run):lo + len(run) + GHOST])):
        step = np.diff(np.concatenate([[e], beyond]))
        want = min(abs(e - f), BAND_SLOPE_RATIO * abs(f - g))
        np.testing.assert_allclose(np.abs(step), want, rtol=1e-12, atol=1e-12)
        assert np.all(step * (1.0 if e >= 0 else -1.0) >= 0)  # away from zero
        assert np.all((beyond >= 0) == (e >= 0))
        if abs(e - f) <= BAND_SLOPE_RATIO * abs(f - g):
            np.testing.assert_allclose(np.abs(step), abs(e - f), rtol=1e-12, atol=1e-12)


def _misspecified_goal(**settings_changes):
    """The misspecified-goal predictor at δ = 0.3 on 0.1 m cells and 21 belief cells (a person between the goals
    (2, +-2) at (2, 0)); with settings_changes, its default settings changed."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    pred = reach.BAFRSPredictor(human, delta=0.3, cell=0.1, belief_cells=21, r0=0.15)
    if settings_changes:
        pred = reach.BAFRSPredictor(human, delta=0.3, cell=0.1, belief_cells=21, r0=0.15,
                                    settings=dataclasses.replace(pred.settings, **settings_changes))
    return pred


POSITION, BELIEF = (2.0, 0.0), (0.50676253, 0.49323747)
TIMES = np.linspace(0.0, 3.0, 13)


@pytest.fixture(scope="module")
def band_and_full():
    """The default (narrow-band) solve and the full-grid solve of the misspecified-goal case, 3 s."""
    band = _misspecified_goal().solve(POSITION, BELIEF, TIMES)
    full = _misspecified_goal(band=None, active_box=False).solve(POSITION, BELIEF, TIMES)
    return band, full


def _band_above_full_near_front(band, full):
    """Largest (V_band - V_full) / dx over the cells within 2 cells of the full grid's front (|V_full| < 2 dx),
    after the start: positive where the band's set is smaller."""
    dx = full.grid.spacing[0]
    a, b = full.values[1:], band.values[1:]
    near = np.abs(a) < 2 * dx
    return float(((b - a)[near]).max() / dx)


def test_inflow_band_ends_stay_bounded_on_the_misspecified_goal_case(band_and_full):
    """The band's ends along x and y are inflow ends on the trailing sides of the sets moving north and south.
    The band's values stay within 3 times the initial values' largest (the exact solution stays within it; the
    full grid within 1.2 times; without the limit the band reached 21 times), and next to the full grid's front
    the band's values are less than a cell above the full grid's (3.4 cells without the limit; 0.43 with it)."""
    band, full = band_and_full
    top = band.values[0].max()
    assert full.values.max() <= 1.2 * top
    assert band.values.max() <= 3.0 * top
    assert _band_above_full_near_front(band, full) < 1.0


def test_a_wide_band_reaches_the_full_grid_on_a_long_inflow_case(band_and_full):
    """No edge rule is exact at an inflow end (its values come from cells the band does not update): the default
    band (7 cells along x and y) is up to 3.3 cells from the full grid next to its front on this case (0.43 cells
    above it), while a band of 20 cells along x and y is within 0.05 cell of the full grid there and at most
    0.01 cell above it: the deviation is the band's width, not a fault of the scheme."""
    band, full = band_and_full
    wide = _misspecified_goal(band=(20, 20, 10)).solve(POSITION, BELIEF, TIMES)
    dx = full.grid.spacing[0]
    near = np.abs(full.values[1:]) < 2 * dx
    assert np.abs(wide.values[1:] - full.values[1:])[near].max() <= 0.05 * dx
    assert _band_above_full_near_front(wide, full) <= 0.01
    assert np.abs(band.values[1:] - full.values[1:])[near].max() > 0.05 * dx  # the default's width does matter


def test_predicted_occupancy_covers_the_full_grid_one_on_the_misspecified_goal_case():
    """The predictions themselves (margins and belief allowance included): every set of the full grid's
    prediction lies inside the default prediction's, to 1/100 of a cell."""
    a = _misspecified_goal(band=None, active_box=False).predict(POSITION, BELIEF, TIMES)
    b = _misspecified_goal().predict(POSITION, BELIEF, TIMES)
    dx = 0.1
    for k in range(len(TIMES)):
        assert a.sets[k].difference(b.sets[k].buffer(0.01 * dx)).is_empty, f"t = {TIMES[k]} s"
