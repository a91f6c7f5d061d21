"""Tighter BA-FRS sets at the same safety: the area against a converged reference, containment, the exact disk.

The case (issue 11): goals (2.5, 1) and (2.5, -2), sigma pi/5, speed 0.6 m/s, δ 0.15, prior (0.7, 0.3), 1.2 s.
Offline (benchmarks/study_bafrs_resolution.py --tightness) the raw set at T (no margin) converges to
0.977 m^2 (xy cell 0.025 m, 161 belief cells, interval +-0.05; 0.986 m^2 with 81 cells and +-0.1, 0.968 and
0.958 m^2 at 0.05 m). The reference here is the 0.05 m / 81-cell / +-0.1 one (0.968 m^2), 1 % below the
converged area, so the ratio tested is slightly stricter than the converged one.

The default (two hypotheses: 61 belief cells, `belief_estimate="least"`, the smaller of the worst-model bound and
the estimate from a solve at half the belief resolution) grows the set by the one-cell xy margin and 0.049 m at
T; the former default (41 cells, the bound) by 0.12 m, the bound on 61 cells by 0.081 m. `xy_margin="shared"`
(reach.xy_margin) on 41 cells with the bound grows each set by max(one cell, 0.3 cell + the bound): 0.151 m at T
instead of 0.221 m (an option: benchmarks/study_bafrs_xy_margin.py measures where it does not cover the xy lag).
Each is checked for containment of the references and of the δ-likely paths.
"""
import numpy as np
import pytest
import shapely

import reach
from reach import Settings
from test_bafrs import delta_likely_paths, share_inside

TIMES = np.linspace(0.0, 1.2, 13)
BELIEF = (0.7, 0.3)


@pytest.fixture(scope="module")
def human():
    return reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6, sigma=np.pi / 5)


ESTIMATES = ["default", "former", "bound61", "shared"]
#: the former default (41 belief cells, the bound) and the bound on the default's 61 cells
FORMER = {"belief_cells": 41, "belief_estimate": "bound"}
BOUND61 = {"belief_cells": 61, "belief_estimate": "bound"}


@pytest.fixture(scope="module")
def occupancies(human):
    """The default (61 belief cells, "least"), the former default, the bound on 61 cells, and "shared":
    ``xy_margin="shared"`` on the former default."""
    configs = {"default": {}, "former": FORMER, "bound61": BOUND61, "shared": {**FORMER, "xy_margin": "shared"}}
    return {name: reach.BAFRSPredictor(human, delta=0.15, **kw).predict((0.0, 0.0), BELIEF, TIMES)
            for name, kw in configs.items()}


@pytest.fixture(scope="module")
def default_occupancy(occupancies):
    return occupancies["default"]


@pytest.fixture(scope="module")
def reference(human):
    """The raw (margin 0) sets on a grid twice as fine in x and y, on 81 belief cells (the default 61, the former
    41), with the thinner interval."""
    pred = reach.BAFRSPredictor(human, delta=0.15, cell=0.05, belief_cells=81, belief_halfwidth=0.1, pad=0.3,
                                margin=0.0, clip=False, settings=Settings(integrator="rk2", box_margin=12, band=10))
    return pred.predict((0.0, 0.0), BELIEF, TIMES)


def test_the_default_is_at_most_a_quarter_larger_than_the_converged_raw_set(human, default_occupancy, reference):
    """Issue 11: the default occupancy at most 1.25 times the converged raw set (1.23 measured offline; 1.24
    times this reference, which is 1 % smaller)."""
    pred = reach.BAFRSPredictor(human, delta=0.15)
    assert (pred.belief_cells, pred.belief_estimate) == (61, "least")
    occ, ref = default_occupancy.sets[-1], reference.sets[-1]
    assert 0.93 < ref.area < 1.0  # the offline convergence (0.958-0.986 m^2 over four refinements)
    assert occ.area <= 1.25 * ref.area, (occ.area, ref.area)


def test_the_former_default_is_at_most_two_fifths_larger_and_the_default_smaller(occupancies, reference):
    """41 belief cells with the bound (0.12 m at T): 1.36 times the reference; the default is 9 % smaller."""
    former, default = occupancies["former"].sets[-1], occupancies["default"].sets[-1]
    assert former.area <= 1.4 * reference.sets[-1].area, (former.area, reference.sets[-1].area)
    assert default.area < 0.93 * former.area, (default.area, former.area)


def test_the_least_allowance_is_below_the_bound_on_the_same_grid(occupancies):
    """On 61 cells the halved estimate (0.049 m at T) is smaller than the bound (0.081 m)."""
    least, bound = occupancies["default"].sets[-1], occupancies["bound61"].sets[-1]
    assert least.area < 0.98 * bound.area, (least.area, bound.area)


def test_the_shared_xy_margin_is_at_most_a_quarter_larger(occupancies, reference):
    """xy_margin="shared" on 41 cells with the bound: max(one cell, 0.3 cell + the bound) at each time (0.151 m at
    T instead of 0.221 m)."""
    shared, former = occupancies["shared"].sets[-1], occupancies["former"].sets[-1]
    assert shared.area <= 1.25 * reference.sets[-1].area, (shared.area, reference.sets[-1].area)
    assert shared.area < 0.95 * former.area


@pytest.mark.parametrize("estimate", ESTIMATES)
def test_occupancy_holds_the_finer_reference(occupancies, reference, estimate):
    """Nothing of the finer solve's raw sets is left out (safety against grid refinement)."""
    for k in range(1, len(TIMES)):
        ref = reference.sets[k]
        assert ref.difference(occupancies[estimate].sets[k]).area <= 1e-3 * ref.area, f"t = {TIMES[k]}"


@pytest.mark.parametrize("estimate", ESTIMATES)
def test_occupancy_holds_the_delta_likely_paths(human, occupancies, estimate):
    paths = delta_likely_paths(human, (0.0, 0.0), BELIEF, TIMES, 0.15, n=400, seed=3)
    all_times, final = share_inside(occupancies[estimate], paths, TIMES)
    assert all_times >= 0.99 and final >= 0.99, (all_times, final)


def test_every_set_is_inside_the_exact_full_frs_disk(human, default_occupancy):
    """The sets are clipped to r0 + v t around the measurement: none sticks out of the full FRS, and the clip is
    what makes the set smaller than the margin-buffered one."""
    unclipped = reach.BAFRSPredictor(human, delta=0.15, clip=False).predict((0.0, 0.0), BELIEF, TIMES)
    for k in range(1, len(TIMES)):
        exact = shapely.Point(0.0, 0.0).buffer(0.1 + 0.6 * TIMES[k], quad_segs=256)
        assert default_occupancy.sets[k].difference(exact).area < 1e-3 * exact.area
    assert default_occupancy.sets[-1].area < 0.9 * unclipped.sets[-1].area


@pytest.mark.parametrize("radius", [0.05, 1.0, 7.3])
def test_reach_disk_contains_the_disk_and_barely_more(radius):
    rng = np.random.default_rng(0)
    th = rng.uniform(-np.pi, np.pi, 2000)
    center = (1.5, -2.0)
    poly = reach.reach_disk(center, radius)
    on_circle = np.stack([center[0] + radius * np.cos(th), center[1] + radius * np.sin(th)], 1)
    assert np.all(shapely.covers(poly, shapely.points(on_circle)))
    far = np.max(np.hypot(*(np.asarray(poly.exterior.coords) - center).T))
    assert far <= radius * (1.0 / np.cos(np.pi / 128) + 1e-8)


def test_clip_to_reach_keeps_reachable_points_and_empty_sets():
    times = np.array([0.0, 1.0, 2.0])
    big = shapely.box(-10, -10, 10, 10)
    occ = reach.Occupancy(times, [big, big, shapely.Polygon()])
    out = reach.clip_to_reach(occ, (1.0, 1.0), 0.2, 0.5)
    assert out.sets[2].is_empty
    assert abs(out.sets[1].area - np.pi * 0.7 ** 2) < 0.01 * np.pi * 0.7 ** 2
    assert out.sets[1].covers(shapely.Point(1.0 + 0.6999, 1.0))
    with pytest.raises(reach.ReachError, match="speed"):
        reach.clip_to_reach(occ, (0.0, 0.0), 0.1, -1.0)
    with pytest.raises(reach.ReachError, match="center"):
        reach.reach_disk((np.nan, 0.0), 1.0)


@pytest.fixture(scope="module")
def xy_reference(human):
    """The raw sets on xy cells of 0.025 m (a quarter of the default) with the default belief grid (61 cells) and
    interval, clipped to the exact reach disk (only reachable positions count)."""
    pred = reach.BAFRSPredictor(human, delta=0.15, cell=0.025, pad=0.3, margin=0.0)
    return pred.predict((0.0, 0.0), BELIEF, TIMES)


@pytest.mark.parametrize("estimate", ["default", "shared"])
def test_occupancy_holds_the_xy_converged_reference(occupancies, xy_reference, estimate):
    """The quarter-cell solve (the xy lag of the default grid, up to 0.07 m here) is inside at every time (on 61
    belief cells: for the 41 cells of "shared" it holds the belief lag between the two grids too)."""
    for k in range(1, len(TIMES)):
        ref = xy_reference.sets[k]
        assert ref.difference(occupancies[estimate].sets[k]).area <= 1e-3 * ref.area, f"t = {TIMES[k]}"
