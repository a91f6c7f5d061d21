"""A prediction cut by the edge of a user-given grid is never silently smaller than the truth: the predictors
raise `reach.TruncatedPredictionError` (naming the time and the grid) or, on request, mark the occupancy
`truncated_from` that time; the planners refuse a truncated occupancy inside their horizon.

The truth used here is independent of the solver: a person of top speed v from a disk of radius r0 can be
anywhere in the disk of radius r0 + v (t - t0) (the exact full FRS), and nowhere else.
"""
import math

import numpy as np
import pytest
from shapely.geometry import Point

import reach
from reach import (BAFRSPredictor, BayesPredictor, FullFRSPredictor, GoalDirectedHuman, Grid, GridError, Occupancy,
                   ReachWarning, SettingsError, TruncatedPredictionError)
from reach.grid_edges import EDGE_CELLS, edge_contact
from safeplan import DubinsCar, NLPPlanner, PlanStatus, SplinePlanner

HUMAN = GoalDirectedHuman([(2, 2), (2, -2)], speed=0.6, sigma=math.pi / 4)
ISSUE_GRID = Grid((-3, -3), (3, 3), (61, 61))
TIMES = np.linspace(0, 2, 5)


def disk_boundary(center, radius, n=64):
    """n points on the circle of `radius` around `center`: the farthest places the person can be."""
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


# -- the issue's examples ----------------------------------------------------------------------------------------

def test_full_frs_on_a_fixed_grid_raises_when_cut_at_the_edge():
    pred = FullFRSPredictor(0.6, grid=ISSUE_GRID, r0=0.2)
    with pytest.raises(TruncatedPredictionError, match=r"x in \[-3, 3\].*y in \[-3, 3\].*t = 0 s") as info:
        pred.predict((2.8, 0), None, TIMES)
    # the initial disk already reaches x = 3.0, the grid's edge
    assert info.value.time == 0.0 and info.value.bounds == (-3.0, -3.0, 3.0, 3.0)
    assert isinstance(info.value, GridError) and isinstance(info.value, ValueError)


def test_full_frs_mark_gives_the_first_cut_time_and_complete_sets_before_it():
    pred = FullFRSPredictor(0.6, grid=ISSUE_GRID, r0=0.2, on_edge="mark")
    occ = pred.predict((2.8, 0), None, TIMES)
    # the issue: (3.5, 0) is reachable at t = 2 but outside the grid, so outside the set; the occupancy says so
    assert not occ.contains([[3.5, 0.0]], 2.0)[0]
    assert occ.truncated_from == 0.0 and occ.is_truncated_by(0.0)
    # from (1.5, 0) the true disk of radius 0.2 + 0.6 t reaches the band of EDGE_CELLS cells inside x = 3
    # (x >= 2.8) first at t = 1.83 s: the first output time after that is 2.0, and the sets before are complete
    occ = pred.predict((1.5, 0), None, TIMES)
    assert occ.truncated_from == 2.0
    for t in TIMES[TIMES < 2.0]:
        assert occ.contains(disk_boundary((1.5, 0), 0.2 + 0.6 * t), t).all(), t
    with pytest.raises(TruncatedPredictionError, match="t = 2 s"):
        FullFRSPredictor(0.6, grid=ISSUE_GRID, r0=0.2).predict((1.5, 0), None, TIMES)


def test_full_frs_well_inside_a_fixed_grid_is_not_marked():
    occ = FullFRSPredictor(0.6, grid=ISSUE_GRID, r0=0.2).predict((0.3, -0.2), None, TIMES)
    assert occ.truncated_from is None
    for t in TIMES:
        assert occ.contains(disk_boundary((0.3, -0.2), 0.2 + 0.6 * t), t).all()


BAFRS_GRID = Grid((-2, -2, 0), (2, 2, 1), (21, 21, 11))


@pytest.fixture(scope="module")
def bafrs_marking():
    return BAFRSPredictor(HUMAN, 0.2, grid=BAFRS_GRID, r0=0.15, on_edge="mark")


def test_bafrs_on_a_fixed_grid_raises_or_marks(bafrs_marking):
    times = np.linspace(0, 1.5, 4)
    with pytest.raises(TruncatedPredictionError, match=r"x in \[-2, 2\]") as info:
        BAFRSPredictor(HUMAN, 0.2, grid=BAFRS_GRID, r0=0.15).predict((1.2, 0), [0.5, 0.5], times)
    occ = bafrs_marking.predict((1.2, 0), [0.5, 0.5], times)
    assert occ.truncated_from == info.value.time
    # the person walks toward x = 2 (both goals lie there): the true reach 1.2 + 0.15 + 0.6 t crosses the band
    # x >= 1.6 from t = 0.42 s on, and the BA-FRS keeps the headings toward the goals
    assert 0.0 < occ.truncated_from <= 1.0


def test_bafrs_belief_axis_ends_are_no_edge(bafrs_marking):
    # a belief next to (1, 0): the initial belief box reaches the belief axis' end P_1 = 1, which is no edge
    big = Grid((-3, -3, 0), (3, 3, 1), (31, 31, 11))
    pred = BAFRSPredictor(HUMAN, 0.2, grid=big, r0=0.15)
    times = np.linspace(0, 1.0, 3)
    occ = pred.predict((0, 0), [0.95, 0.05], times)
    assert occ.truncated_from is None
    values = pred.last_solution.values
    assert np.any(values[:, :, :, -1] <= 0)   # the set does touch P_1 = 1


def test_bayes_on_a_fixed_grid_raises_or_marks_instead_of_only_warning():
    grid = Grid((-0.6, -0.6), (0.6, 0.6), (25, 25))
    times = np.linspace(0, 1.5, 4)
    with pytest.raises(TruncatedPredictionError, match=r"x in \[-0.6, 0.6\]"):
        BayesPredictor(HUMAN, grid=grid).predict((0, 0), [0.5, 0.5], times)
    occ = BayesPredictor(HUMAN, grid=grid, on_edge="mark").predict((0, 0), [0.5, 0.5], times)
    # the person walks at 0.6 m/s toward x = 2: at 1.5 s most of the probability is beyond x = 0.6
    assert occ.truncated_from is not None and occ.truncated_from <= 1.0
    # the distribution itself still warns (it is not an obstacle), with our warning class
    with pytest.warns(ReachWarning, match="left the grid"):
        BayesPredictor(HUMAN, grid=grid).distribution((0, 0), [0.5, 0.5], times)


def test_bayes_well_inside_a_fixed_grid_is_not_marked():
    grid = Grid((-2, -2.5), (3, 2.5), (101, 101))
    occ = BayesPredictor(HUMAN, grid=grid, cell=0.05).predict((0, 0), [0.5, 0.5], np.linspace(0, 1.5, 4))
    assert occ.truncated_from is None


@pytest.mark.parametrize("make", [
    lambda e: FullFRSPredictor(0.6, on_edge=e), lambda e: BAFRSPredictor(HUMAN, 0.2, on_edge=e),
    lambda e: BayesPredictor(HUMAN, on_edge=e)])
def test_on_edge_must_be_raise_or_mark(make):
    with pytest.raises(SettingsError, match="on_edge"):
        make("clip")


# -- the edge test itself ----------------------------------------------------------------------------------------

def test_edge_contact_on_synthetic_fields():
    grid = Grid((0, 0), (1, 1), (11, 11))
    X, Y = grid.mesh()
    # disks around (0.5, 0.5): a node within EDGE_CELLS = 2 cells (0.2 m) of the edge is inside from radius 0.3 on
    values = np.stack([np.hypot(X - 0.5, Y - 0.5) - r for r in (0.1, 0.29, 0.31, 0.6)])
    assert EDGE_CELLS == 2
    np.testing.assert_array_equal(edge_contact(grid, values), [False, False, True, True])
    assert Occupancy.first_edge_time(grid, [0, 1, 2, 3], values) == 2.0
    assert Occupancy.first_edge_time(grid, [0, 1], values[:2]) is None
    # a periodic axis has no edge
    periodic = Grid((0, 0), (1, 1), (11, 11), periodic=(False, True))
    strip = np.broadcast_to(np.abs(X - 0.5) - 0.1, (1, 11, 11))
    assert not edge_contact(periodic, strip)[0] and edge_contact(grid, strip)[0]
    # the other axes (beliefs) are minimised over: a set at a belief axis' end is no edge
    g3 = Grid((0, 0, 0), (1, 1, 1), (11, 11, 5))
    v3 = np.broadcast_to((np.hypot(X - 0.5, Y - 0.5) - 0.1)[:, :, None], (11, 11, 5)).copy()
    v3[:, :, 1:] = 1.0   # the set lies only on the belief axis' first node
    assert not edge_contact(g3, v3[None])[0]


def test_automatic_windows_never_reach_their_edge():
    """The windows are sized r0 + v horizon + a pad of at least EDGE_CELLS + 1/2 cells, and the true set never
    reaches past r0 + v horizon: so even a zero pad gives no truncation, on coarse and fine cells."""
    times = np.linspace(0, 2.0, 5)
    for cell in (0.1, 0.2, 0.3):
        occ = FullFRSPredictor(0.6, r0=cell, cell=cell, pad=0.0).predict((0.37, -1.21), None, times)
        assert occ.truncated_from is None, cell
        assert occ.contains(disk_boundary((0.37, -1.21), cell + 0.6 * 2.0), 2.0).all()
    occ = BAFRSPredictor(HUMAN, 0.0, cell=0.2, r0=0.15, pad=0.0, belief_cells=11).predict(
        (0.1, 0.05), [0.5, 0.5], times)
    assert occ.truncated_from is None
    occ = BayesPredictor(HUMAN, cell=0.1, margin=0.0).predict((0.1, 0.05), [0.5, 0.5], times)
    assert occ.truncated_from is None


# -- the occupancy keeps the mark ----------------------------------------------------------------------------

def test_a_truncated_occupancy_keeps_its_mark_through_operations():
    times = np.array([0.0, 0.5, 1.0])
    occ = Occupancy.from_disks(times, np.zeros((3, 2)), [0.1, 0.4, 0.7])
    cut = Occupancy(occ.times, occ.sets, truncated_from=0.5)
    assert "truncated from 0.5 s" in repr(cut)
    assert cut.buffer(0.2).truncated_from == 0.5
    assert cut.shifted_time(2.0).truncated_from == 2.5
    assert cut.union(occ).truncated_from == 0.5 and occ.union(cut).truncated_from == 0.5
    assert cut.union(Occupancy(times, occ.sets, truncated_from=1.0)).truncated_from == 0.5
    assert occ.union(occ).truncated_from is None
    assert cut.replace_sets([Point(0, 0).buffer(1.0)] * 3).truncated_from == 0.5
    back = Occupancy.from_dict(cut.to_dict())
    assert back.truncated_from == 0.5 and Occupancy.from_dict(occ.to_dict()).truncated_from is None
    assert not cut.is_truncated_by(0.49) and cut.is_truncated_by(0.5) and not occ.is_truncated_by(1e9)
    for bad in (np.nan, "soon", math.inf):
        with pytest.raises(reach.OccupancyError, match="truncated_from"):
            Occupancy(times, occ.sets, truncated_from=bad)


# -- the planners refuse it --------------------------------------------------------------------------------------

@pytest.fixture(scope="module", params=["nlp", "spline"])
def planner(request):
    return NLPPlanner(DubinsCar()) if request.param == "nlp" else SplinePlanner(DubinsCar())


def far_person(truncated_from):
    """A person standing 4 m away (never in the way), over 4 s, truncated from `truncated_from` (s) or not."""
    times = np.linspace(0.0, 4.0, 9)
    base = Occupancy.from_disks(times, np.tile([0.0, 4.0], (9, 1)), 0.3)
    return Occupancy(base.times, base.sets, truncated_from=truncated_from)


@pytest.mark.parametrize("cut", [0.0, 1.5, 2.99])
def test_planners_refuse_an_occupancy_truncated_inside_the_horizon(planner, cut):
    planner.reset()
    plan = planner.plan([0, 0, 0, 0], [2.0, 0.0], humans=[far_person(None), far_person(cut)])
    assert plan.status == PlanStatus.UNSAFE_PREDICTION and not plan.ok
    assert "human 1" in plan.message and "truncated" in plan.message
    assert plan.to_dict()["status"] == "unsafe_prediction"
    # the trajectory is the braking plan: from rest the robot stays where it is
    np.testing.assert_allclose(plan.states[:, :2], 0.0, atol=1e-12)


def test_planners_plan_when_the_cut_is_beyond_the_horizon(planner):
    planner.reset()
    plan = planner.plan([0, 0, 0, 0], [2.0, 0.0], humans=[far_person(3.5)])   # the horizon ends at 3.0 s
    assert plan.ok and plan.status == PlanStatus.OK


def test_an_episode_log_keeps_the_mark():
    import json

    from safeplan.episode_steps import HumanStep
    for mark in (1.5, None):
        step = HumanStep(observed=[0.0, 0.0], belief=[1.0], occupancy=far_person(mark))
        back = HumanStep.from_dict(json.loads(json.dumps(step.to_dict())))
        assert back.occupancy.truncated_from == mark


def test_clip_to_reach_keeps_the_truncation_mark():
    occ = reach.Occupancy(np.array([0.0, 1.0]), [Point(0, 0).buffer(0.2), Point(0, 0).buffer(2.0)],
                          truncated_from=1.0)
    clipped = reach.clip_to_reach(occ, (0.0, 0.0), 0.2, 0.6)
    assert clipped.truncated_from == 1.0
    assert clipped.at(1.0).area < occ.at(1.0).area
