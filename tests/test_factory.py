"""safeplan.factory: the closed loop predicts observed-heading people through the BA-FRS symmetry cache, and its
sets hold the direct solves' (up to the containment margin and a cell for the rotation)."""
from __future__ import annotations

import numpy as np
import pytest

import reach
from safeplan import load_scenario, simulate
from safeplan.errors import ScenarioError
from safeplan.factory import build_predictor
from safeplan.scenario import check_scenario, scenario_from_dict


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SAFEPLAN_CACHE", str(tmp_path / "cache"))


def _eth(cache: bool, duration: float = 2.0):
    d = load_scenario("eth_replay").to_dict()
    d["predictor"]["bafrs"]["cache"] = cache
    return scenario_from_dict(d).with_options(duration=duration)


def test_observed_heading_people_share_one_table_and_goal_directed_ones_solve_directly():
    sc = _eth(True)
    models = [h.model.build(0.3 * i) for i, h in enumerate(sc.humans[:2])]
    shared: dict = {}
    a, b = (build_predictor(sc.predictor, m, "bafrs", shared) for m in models)
    assert isinstance(a, reach.HeadingView) and a.cached is b.cached and len(shared) == 1
    assert a.heading == pytest.approx(0.0) and b.heading == pytest.approx(0.3)
    direct = build_predictor(_eth(False).predictor, models[0], "bafrs")
    assert isinstance(direct, reach.BAFRSPredictor)
    goal = reach.GoalDirectedHuman([(2.0, 2.0), (2.0, -2.0)])
    assert isinstance(build_predictor(sc.predictor, goal, "bafrs", shared), reach.BAFRSPredictor)


def test_the_closed_loop_through_the_cache_covers_the_direct_predictions():
    cached = simulate(_eth(True), predictor="bafrs", planner="spline")
    direct = simulate(_eth(False), predictor="bafrs", planner="spline")
    cell = 0.3
    compared = 0
    for sc_step, sd_step in zip(cached.steps, direct.steps):
        for hc, hd in zip(sc_step.humans, sd_step.humans):
            assert (hc.occupancy is None) == (hd.occupancy is None)
            if hc.occupancy is None:
                continue
            assert hc.belief == pytest.approx(hd.belief)
            for t in hd.occupancy.times:
                # the grid is not rotation-invariant: a rotated table entry may lag the direct set by a cell
                missed = hd.occupancy.at(t).difference(hc.occupancy.at(t).buffer(cell)).area
                assert missed < 1e-6
            compared += 1
    assert compared >= 5
    # every cached prediction was a table lookup (the direct predictor's timings have no "lookup")
    assert all("lookup" in h.timing for s in cached.steps for h in s.humans if h.occupancy is not None)
    assert not any("lookup" in h.timing for s in direct.steps for h in s.humans if h.occupancy is not None)


def test_cache_option_is_checked():
    d = load_scenario("eth_replay").to_dict()
    d["predictor"]["bafrs"]["cache"] = "yes"
    with pytest.raises(ScenarioError, match="predictor.bafrs.cache"):
        check_scenario(scenario_from_dict(d))
    d["predictor"]["bafrs"]["cache"] = True
    d["predictor"]["bafrs"]["belief_intervals"] = "many"
    with pytest.raises(ScenarioError, match="predictor.bafrs.belief_intervals"):
        check_scenario(scenario_from_dict(d))
    d["predictor"]["bafrs"]["belief_intervals"] = 10
    check_scenario(scenario_from_dict(d))
    d["predictor"]["bafrs"]["cache"] = False      # a table option without the table is refused by the class
    with pytest.raises(ScenarioError, match="belief_intervals"):
        check_scenario(scenario_from_dict(d))
