"""What the three predictors do with any input: an error of ours (a `reach.ReachError` naming the value) or an
occupancy that holds the truth where one is known.

The truth is independent of the solvers: a person of top speed v measured within r0 of a point at t0 can be
anywhere in the disk of radius r0 + v (t - t0) around it (the exact full FRS) and nowhere else. The full FRS and
the BA-FRS with δ = 0 (every heading allowed) must contain that disk; every predictor's sets lie inside it (up
to its grid margin); a set cut by a fixed grid must be marked truncated from that time.
"""
import math
import tracemalloc

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import reach
from reach import (BAFRSPredictor, BayesPredictor, FullFRSPredictor, GoalDirectedHuman, Grid, GridError, ModelError,
                   ReachError)

HUMAN = GoalDirectedHuman([(2, 2), (2, -2)], speed=0.6, sigma=math.pi / 4)
V = HUMAN.speed
# coarse settings: every solve here takes milliseconds
R0 = 0.2
FRS_CELL = 0.2
# (belief_cells = 7 loses up to 0.16 m of the exact disk at 1.5 s on these cells; 21, the scenarios' value, does not)
BAFRS = dict(cell=0.25, r0=0.18, belief_cells=21, n_headings=24)
BAYES = dict(cell=0.1, dt=0.1)
FIXED = Grid((-2, -2), (2, 2), (21, 21))
PROPERTY = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def predictors():
    return {"frs": FullFRSPredictor(V, r0=R0, cell=FRS_CELL),
            "bafrs": BAFRSPredictor(HUMAN, 0.0, **BAFRS),
            "bafrs_delta": BAFRSPredictor(HUMAN, 0.2, **BAFRS),
            "bayes": BayesPredictor(HUMAN, **BAYES)}


def circle(center, radius, n=48):
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)])


# -- issue 10, item 12: each case ----------------------------------------------------------------------------------

ALL = ["frs", "bafrs", "bayes"]


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("times, words", [
    ([[0, 0.25], [0.5, 0.75]], "one flat sequence"),       # was flattened to four times
    ([0.0], "at least two"),                                # BayesPredictor accepted a single time
    ([], "at least two"),
    ([0.0, 0.5, 0.5], "strictly increasing"),
    ([0.0, np.nan], "finite"),
    ("ab", "sequence of numbers"),
    (None, "got None"),
])
def test_bad_times_are_refused_alike(predictors, name, times, words):
    with pytest.raises(ModelError, match=words):
        predictors[name].predict((0, 0), [0.5, 0.5], times)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("position", ["ab", None, (1.0,), (1.0, 2.0, 3.0), [[1.0, 2.0]], (np.inf, 0.0), ("a", 1)])
def test_bad_positions_are_refused_alike(predictors, name, position):
    with pytest.raises(ModelError, match="position must be two finite coordinates") as info:
        predictors[name].predict(position, [0.5, 0.5], [0.0, 0.5])
    assert repr(position) in str(info.value) or str(position) in str(info.value)


@pytest.mark.parametrize("name", ["bafrs", "bayes"])
@pytest.mark.parametrize("belief", ["ab", [[0.5, 0.5]], [0.5], [0.5, 0.6], [np.nan, 1.0], None])
def test_bad_beliefs_are_refused_alike(predictors, name, belief):
    with pytest.raises(ModelError, match="belief"):
        predictors[name].predict((0, 0), belief, [0.0, 0.5])


@pytest.mark.parametrize("name", ALL)
def test_a_huge_horizon_is_refused_before_allocating(predictors, name):
    tracemalloc.start()
    try:
        with pytest.raises(GridError, match=r"GiB, more than the limit reach.grid.MEMORY_LIMIT_BYTES") as info:
            predictors[name].predict((0, 0), [0.5, 0.5], [0, 1e9])
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert "1e+09 s" in str(info.value)
    assert peak < 50e6   # refused from the sizes alone (it was a MemoryError for 35.8 GiB)


def test_the_memory_limit_is_stated_and_adjustable(monkeypatch, predictors):
    with pytest.raises(GridError, match="shape \\(100000, 100000\\)"):
        Grid((0, 0), (1, 1), (100000, 100000))          # one float64 array of 80 GB
    monkeypatch.setattr(reach.grid, "MEMORY_LIMIT_BYTES", 10_000)
    with pytest.raises(GridError, match="more than the limit"):
        predictors["frs"].predict((0, 0), None, [0.0, 1.0])
    monkeypatch.undo()
    assert predictors["frs"].predict((0, 0), None, [0.0, 1.0]).truncated_from is None


def test_goal_directed_human_refuses_repeated_goals():
    with pytest.raises(ModelError, match=r"goals 0 and 1 are the same point \[1.0, 1.0\]"):
        GoalDirectedHuman([[1, 1], [1, 1]])
    with pytest.raises(ModelError, match="goals 0 and 2"):
        GoalDirectedHuman([[1, 1], [2, 2], [1, 1]])
    with pytest.raises(ModelError, match="goals must be numbers"):
        GoalDirectedHuman("ab")
    assert GoalDirectedHuman([[1, 1], [1, 1.001]]).n_lambda == 2   # close but distinct goals are fine


# -- property tests ----------------------------------------------------------------------------------------------

finite = st.floats(-50, 50, allow_nan=False)
positions = st.tuples(finite, finite)
beliefs = st.floats(0.0, 1.0).map(lambda p: [p, 1.0 - p])


@st.composite
def time_grids(draw, max_horizon=2.0):
    """2 to 5 strictly increasing times (s) from a random start, spanning at most max_horizon."""
    t0 = draw(st.floats(-100, 100, allow_nan=False))
    gaps = draw(st.lists(st.floats(0.05, max_horizon / 4), min_size=1, max_size=4))
    return (t0 + np.concatenate([[0.0], np.cumsum(gaps)])).tolist()


# junk of every shape (small numbers, so that a junk list that happens to be valid times stays a cheap solve)
small = st.floats(-3, 3, allow_nan=False)
anything = st.one_of(st.none(), st.text(max_size=3), small, st.lists(st.one_of(small, st.just(math.nan)), max_size=4),
                     st.lists(st.lists(small, max_size=3), max_size=3))


def predict_or_our_error(pred, position, belief, times):
    """The occupancy, or None when the predictor refused the input with an error of ours."""
    try:
        return pred.predict(position, belief, times)
    except ReachError:
        return None


@PROPERTY
@given(position=st.one_of(positions, anything), belief=st.one_of(beliefs, anything),
       times=st.one_of(time_grids(), anything))
@pytest.mark.parametrize("name", ["frs", "bafrs", "bayes"])
def test_any_input_gives_our_error_or_an_occupancy(predictors, name, position, belief, times):
    occ = predict_or_our_error(predictors[name], position, belief, times)
    if occ is not None:
        assert np.allclose(occ.times, np.asarray(times, dtype=float))


@PROPERTY
@given(position=positions, times=time_grids())
@pytest.mark.parametrize("name", ["frs", "bafrs"])
def test_full_frs_and_delta_zero_bafrs_contain_the_exact_disk(predictors, name, position, times):
    """On the automatic window: never truncated, and the set at t contains the disk r0 + v (t - t0)."""
    pred = predictors[name]
    occ = pred.predict(position, [0.5, 0.5], times)
    assert occ.truncated_from is None
    for t in times:
        assert occ.contains(circle(position, pred.r0 + V * (t - times[0])), t).all(), t


@PROPERTY
@given(position=positions, belief=beliefs, times=time_grids(max_horizon=1.5))
@pytest.mark.parametrize("name", ["bafrs_delta", "bayes"])
def test_every_set_lies_in_the_reachable_disk(predictors, name, position, belief, times):
    """The BA-FRS (δ > 0) and the Bayesian sets: inside the disk the person can reach (plus the predictor's grid
    margin and a cell of contouring), never truncated on the automatic window, and the BA-FRS holds the person
    at t0."""
    pred = predictors[name]
    occ = pred.predict(position, belief, times)
    assert occ.truncated_from is None
    r0 = pred.initial_radius if name == "bayes" else pred.r0
    # the BA-FRS: its margin of one xy cell and contouring between nodes (up to a cell); the Bayesian sets:
    # bilinear splatting (up to reach.bayes.SPLAT_SPREAD cells) and contouring (a cell)
    slack = (reach.bayes.SPLAT_SPREAD + 1.0 if name == "bayes" else 2.0) * pred.cell
    for t, g in zip(occ.times, occ.sets):
        farthest = np.hypot(*(shapely.get_coordinates(g) - position).T).max() if not g.is_empty else 0.0
        assert farthest <= r0 + V * (t - times[0]) + slack, t
    if name == "bafrs_delta":
        assert occ.contains(circle(position, pred.r0), times[0]).all()


@PROPERTY
@given(position=st.tuples(st.floats(-2.5, 2.5), st.floats(-2.5, 2.5)), times=time_grids())
def test_on_a_fixed_grid_a_cut_set_is_always_marked(position, times):
    """FullFRS on a fixed 4 m x 4 m grid, on_edge='mark': a position off the grid is a GridError; otherwise at
    every output time the set contains the exact disk, or the occupancy is marked truncated by then."""
    pred = FullFRSPredictor(V, r0=R0, grid=FIXED, on_edge="mark")
    inside = all(-2 <= c <= 2 for c in position)
    if not inside:
        with pytest.raises(GridError, match="outside the predictor's grid"):
            pred.predict(position, None, times)
        return
    occ = pred.predict(position, None, times)
    for t in times:
        disk = circle(position, R0 + V * (t - times[0]))
        if not occ.is_truncated_by(t):
            assert occ.contains(disk, t).all(), (t, occ.truncated_from)
        # a true disk that leaves the grid can only be reported as truncated
        if np.abs(disk).max() > 2.0:
            assert occ.is_truncated_by(t)
    # and the default refuses exactly the marked cases
    if occ.truncated_from is not None:
        with pytest.raises(reach.TruncatedPredictionError) as info:
            FullFRSPredictor(V, r0=R0, grid=FIXED).predict(position, None, times)
        assert info.value.time == occ.truncated_from
