"""Tighter BA-FRS sets at the same safety: the area against a converged reference, containment, the exact disk.

The case (issue 11): goals (2.5, 1) and (2.5, -2), sigma pi/5, speed 0.6 m/s, δ 0.15, prior (0.7, 0.3), 1.2 s.
Offline (benchmarks/study_bafrs_resolution.py --tightness) the raw set at T (no margin) converges to
0.976 m^2 (xy cell 0.025 m, 161 belief cells, interval +-0.05; 0.986 m^2 with 81 cells and +-0.1, 0.957 and
0.967 m^2 at 0.05 m). The reference here is the 0.05 m / 81-cell / +-0.1 one, 1 % below the converged area, so
the ratio tested is slightly stricter than the converged one.

The default belief allowance is the worst-model bound (0.12 m at T here); `belief_estimate="least"`, the smaller of
it and the estimate from a solve at half the belief resolution, is 0.097 m. Both are checked for containment.
`xy_margin="shared"` (reach.xy_margin) grows each set by max(one cell, 0.3 cell + the bound): 0.151 m at T
instead of 0.221 m, 1.23 times the converged area (an option: benchmarks/study_bafrs_xy_margin.py measures where it
does not cover the xy lag). Each is checked for containment of the references and of the δ-likely paths.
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


ESTIMATES = ["bound", "least", "shared"]


@pytest.fixture(scope="module")
def occupancies(human):
    """The default (one-cell xy margin, the bound), "least", and "shared": ``xy_margin="shared"`` with the bound."""
    occ = {est: reach.BAFRSPredictor(human, delta=0.15, belief_estimate=est).predict((0.0, 0.0), BELIEF, TIMES)
           for est in ("bound", "least")}
    occ["shared"] = reach.BAFRSPredictor(human, delta=0.15, xy_margin="shared").predict((0.0, 0.0), BELIEF, TIMES)
    return occ


@pytest.fixture(scope="module")
def default_occupancy(occupancies):
    return occupancies["bound"]


@pytest.fixture(scope="module")
def reference(human):
    """The raw (margin 0) sets on a grid twice as fine in x and y and in belief, with the thinner interval."""
    pred = reach.BAFRSPredictor(human, delta=0.15, cell=0.05, belief_cells=81, belief_halfwidth=0.1, pad=0.3,
                                margin=0.0, clip=False, settings=Settings(integrator="rk2", box_margin=12, band=10))
    return pred.predict((0.0, 0.0), BELIEF, TIMES)


def test_occupancy_is_at_most_two_fifths_larger_than_the_converged_raw_set(default_occupancy, reference):
    occ, ref = default_occupancy.sets[-1], reference.sets[-1]
    assert 0.93 < ref.area < 1.0  # the offline convergence (0.957-0.986 m^2 over four refinements)
    # 1.15 with the xy margin alone; the belief-resolution bound (0.12 m at T on 41 belief cells) adds the rest
    assert occ.area <= 1.4 * ref.area, (occ.area, ref.area)


def test_the_least_allowance_is_at_most_a_third_larger_and_below_the_bound(occupancies, reference):
    least, bound = occupancies["least"].sets[-1], occupancies["bound"].sets[-1]
    assert least.area <= 1.33 * reference.sets[-1].area, (least.area, reference.sets[-1].area)
    assert least.area < 0.985 * bound.area


def test_the_shared_xy_margin_is_at_most_a_quarter_larger(occupancies, reference):
    """xy_margin="shared": max(one cell, 0.3 cell + the bound) at each time (0.151 m at T instead of 0.221 m)."""
    shared, bound = occupancies["shared"].sets[-1], occupancies["bound"].sets[-1]
    assert shared.area <= 1.25 * reference.sets[-1].area, (shared.area, reference.sets[-1].area)
    assert shared.area < 0.95 * bound.area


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
    """The raw sets on xy cells of 0.025 m (a quarter of the default) with the default belief grid and interval,
    clipped to the exact reach disk (only reachable positions count)."""
    pred = reach.BAFRSPredictor(human, delta=0.15, cell=0.025, pad=0.3, margin=0.0)
    return pred.predict((0.0, 0.0), BELIEF, TIMES)


@pytest.mark.parametrize("estimate", ["bound", "shared"])
def test_occupancy_holds_the_xy_converged_reference(occupancies, xy_reference, estimate):
    """The quarter-cell solve (the xy lag of the default grid, up to 0.07 m here) is inside at every time."""
    for k in range(1, len(TIMES)):
        ref = xy_reference.sets[k]
        assert ref.difference(occupancies[estimate].sets[k]).area <= 1e-3 * ref.area, f"t = {TIMES[k]}"
