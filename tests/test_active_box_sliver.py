"""A part of the set thinner than the grid's resolution: the active box and the narrow band keep it.

The case: `RationalIrrationalHuman(sigma=0.3, goal=(0, 4))`, δ = 0.5, γ = 1, 0.1 m cells, 21 belief cells, 3 s,
belief (0.5, 0.5) at the origin. Below P(rational) ≈ 0.291 no heading is δ-likely, so the BA-FRS allows every
heading there; the initial belief box [0.3, 0.7], grown by half a belief cell, reaches 0.275 and so puts a sliver
of the initial set, 0.3 belief cells thick, into that region. From 0.75 s no node of that part has V <= 0 (V of a
few hundredths of a cell), and on the full grid it grows back from 2.75 s. The active box of {V <= 0} and the band
of its sign changes dropped it, so the default solve stayed empty where the full grid's set grew back. The same
case's other part (beliefs moving toward "rational") becomes thinner than a belief cell and vanishes on every
grid by 2.75 s, while δ-likely paths (`reach.sample_delta_likely_paths`) still walk there: the predictor falls
back to the full FRS disk from the time a part of the set has no successor (`reach.lost_parts`).
"""
from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from shapely.geometry import Point

import reach
from reach.lost_parts import first_lost_part

TIMES = np.linspace(0.0, 3.0, 13)
CELL = 0.1


@pytest.fixture(scope="module")
def predictors():
    human = reach.RationalIrrationalHuman(sigma=0.3, goal=(0, 4))
    # the bound: the same belief allowance for both (the halved estimate would differ with the solves compared)
    default = reach.BAFRSPredictor(human, delta=0.5, gamma=1.0, cell=CELL, belief_cells=21, belief_estimate="bound")
    full = reach.BAFRSPredictor(human, delta=0.5, gamma=1.0, cell=CELL, belief_cells=21, belief_estimate="bound",
                                settings=dataclasses.replace(default.settings, band=None, active_box=False))
    return human, default, full


@pytest.fixture(scope="module")
def solutions(predictors):
    _, default, full = predictors
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", reach.ReachWarning)  # the set {V <= 0} vanishes for a moment (2.74 s)
        return (default.solve((0, 0), (0.5, 0.5), TIMES).values, full.solve((0, 0), (0.5, 0.5), TIMES).values)


def test_the_sliver_is_thinner_than_a_cell_and_grows_back_on_the_full_grid(solutions):
    """The premise, on the full grid: the low-belief part (P(rational) <= 0.35, belief nodes 0..7) has no node
    with V <= 0 from 0.75 s to 2.5 s, but nodes with V of at most a fifth of a cell, and V <= 0 again at 3 s."""
    _, full = solutions
    low = full[:, :, :, :8]
    least = low.min(axis=(1, 2, 3))
    assert np.all(least[3:11] > 0.0) and np.all(least[3:11] < 0.2 * CELL)
    assert least[-1] < 0.0


def test_the_default_solve_keeps_what_the_full_grid_grows_back(solutions):
    """Every node of the full grid's set {V <= 0} has V <= 1/100 of a cell in the default solve (the active box
    and the narrow band), at every time: the full grid's set lies inside the default's grown by 1/100 of a cell
    of V. With the box and band of {V <= 0} alone the default was 0.89 cells of V above the full grid at 3 s
    (its set there empty)."""
    default, full = solutions
    for k in range(len(TIMES)):
        inside = full[k] <= 0.0
        gap = float(np.max(default[k][inside] - full[k][inside], initial=0.0))
        assert gap <= 0.01 * CELL, (TIMES[k], gap / CELL)
    assert np.count_nonzero(default[-1] <= 0.0) >= np.count_nonzero(full[-1] <= 0.0) > 0


def _outside_distance(a, b) -> float:
    """The largest distance (m) from a point of a's boundary (every mm) to b."""
    if a.is_empty:
        return 0.0
    if b.is_empty:
        return np.inf
    points = [c for g in getattr(a, "geoms", [a]) for c in g.exterior.segmentize(0.001).coords]
    return max(b.distance(Point(c)) for c in points)


def test_every_set_of_the_full_grids_prediction_lies_inside_the_defaults(predictors):
    """The predictions: the full grid's set at every time inside the default's to 0.02 cells (measured 0.012 at
    2.25 s, the band's own gap on this shallow set; 0.023 before the fix). Both fall back to the full FRS disk at
    2.75 s and 3 s, where the part toward "rational" vanished while the low-belief part grew back."""
    _, default, full = predictors
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", reach.ReachWarning)
        a = full.predict((0, 0), (0.5, 0.5), TIMES)
        b = default.predict((0, 0), (0.5, 0.5), TIMES)
    for k in range(len(TIMES)):
        assert _outside_distance(a.sets[k], b.sets[k]) <= 0.02 * CELL, TIMES[k]
    assert default.last_timing["empty_times_replaced"] == 2


def test_delta_likely_paths_stay_inside_the_default_prediction(predictors):
    """Monte-Carlo: δ-likely paths from the measurement (held-out truth) lie inside every set of the default
    prediction, also at 2.75 s and 3 s, where the grid's set has lost the part they walk in."""
    human, default, _ = predictors
    with pytest.warns(reach.ReachWarning, match="a part of it vanished numerically"):
        occ = default.predict((0, 0), (0.5, 0.5), TIMES)
    pos, _, info = reach.sample_delta_likely_paths(human, (0, 0), (0.5, 0.5), TIMES, 0.5, 1.0, n=300, rng=3,
                                                   initial_radius=0.1, return_info=True)
    valid = info["valid"]
    assert valid.sum() > 250
    for k in range(len(TIMES)):
        region = occ.sets[k].buffer(1e-9)
        assert all(region.contains(Point(*p)) for p in pos[valid, k]), TIMES[k]


def test_first_lost_part_finds_a_part_without_a_successor():
    """Two parts moving 1 cell per output; at the third output one of them is gone: the index is 3 (not at 1 or
    2, where each part has a successor within reach); a set that only moves and grows has none."""
    shape = (40, 40)
    P = np.ones((5,) + shape)
    for k in range(5):
        P[k, 5 + k:8 + k, 5:8] = -1.0       # a part moving along x
        if k < 3:
            P[k, 30:33, 30 - k:33 - k] = -1.0   # another moving along -y, lost at k = 3
    times = np.arange(5) * 0.1
    assert first_lost_part(P, times, (0.1, 0.1), speed=1.0) == 3
    grow = np.ones((5,) + shape)
    for k in range(5):
        grow[k, 10 - k:12 + k, 10 - k:12 + k] = -1.0
    assert first_lost_part(grow, times, (0.1, 0.1), speed=1.0) is None
    empty = grow.copy()
    empty[4] = 1.0
    assert first_lost_part(empty, times, (0.1, 0.1), speed=1.0) == 4
