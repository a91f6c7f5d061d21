"""The BA-FRS on the coarse belief grids the library ships contains the converged set.

On a coarse belief grid the BA-FRS's (x, y) projection converges from below (the belief slab is eroded), so every
set is grown by a belief-resolution allowance on top of the xy margin: by default the bound
`reach.belief_resolution.belief_allowance`; `belief_estimate="least"` takes the smaller of it and the estimate from a
solve at half the belief resolution (from 21 belief cells). These tests check, on small cases, that the shipped configurations (the scenarios' and the recorded
windows' cell, belief cells, r0 and δ) with the library's margins contain a reference on a fine belief grid, that
without the allowance they do not (so the allowance is needed and the test can fail), and that Monte-Carlo δ-likely
paths of the observed-heading model stay inside at 15 belief cells.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely

import reach
from reach.belief_resolution import BELIEF_LAG_RATE, BELIEF_SAFETY, belief_allowance
from safeplan.recorded.windows import BAFRS_OPTIONS

SCENARIOS = Path(__file__).resolve().parent.parent / "safeplan" / "scenarios"
TIMES = np.linspace(0.0, 1.5, 7)
ORIGIN = np.zeros(2)


def two_goal():
    return reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)


def observed():
    return reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=0.0)


def sticks_out(ref, occ) -> float:
    """How far (m) the boundary of `ref` reaches outside `occ` (0 when ref is inside)."""
    geoms = getattr(ref, "geoms", [ref])
    pts = np.vstack([np.asarray(g.exterior.coords) for g in geoms])
    return float(shapely.distance(occ, shapely.points(pts)).max())


def worst(ref_sets, sets) -> float:
    return max(sticks_out(r, s) for r, s in zip(ref_sets[1:], sets[1:]) if not r.is_empty)


def raw_sets(pred, times):
    """The raw zero level sets of the predictor's last solve, clipped to the exact reach disk (the truth is in it)."""
    sol = pred.last_solution
    raw = reach.Occupancy.from_values(sol.grid, times, sol.values, dims=(0, 1), margin=0.0)
    return reach.clip_to_reach(raw, ORIGIN, pred.r0, float(pred.human.speed)).sets


def shipped_configs():
    """(name, model kind, cell (m), belief cells, r0 (m), δ) of every shipped BA-FRS configuration."""
    out = []
    for path in sorted(SCENARIOS.glob("*.toml")):
        data = tomllib.loads(path.read_text())
        opts = data.get("predictor", {}).get("bafrs", {})
        kinds = {h["model"]["kind"] for h in data.get("humans", []) if "model" in h}
        for kind in sorted(kinds & {"goal_directed", "rational_irrational"}):
            out.append((f"{path.stem}:{kind}", kind, float(opts["cell"]), int(opts["belief_cells"]),
                        float(data["predictor"]["r0"]), float(opts["delta"])))
    out.append(("recorded windows", "rational_irrational", float(BAFRS_OPTIONS["cell"]),
                int(BAFRS_OPTIONS["belief_cells"]), 0.2, 0.1))
    # the same (kind, cell, belief cells, δ) once; cells below 0.15 m would make the fine reference too dear here
    seen, unique = set(), []
    for c in out:
        key = (c[1], c[2], c[3], round(max(c[4], 0.75 * c[2]), 3), c[5])
        if key not in seen and c[2] >= 0.15:
            seen.add(key)
            unique.append(c)
    return unique


def predictor(kind, cell, belief_cells, r0, delta, halfwidth=0.2, **kw):
    human = two_goal() if kind == "goal_directed" else observed()
    return reach.BAFRSPredictor(human, delta=delta, cell=cell, belief_cells=belief_cells, r0=max(r0, 0.75 * cell),
                                belief_halfwidth=halfwidth, **kw)


def reference(kind, cell, r0, delta, belief, belief_cells=81):
    """The raw sets (margin 0) on a fine belief grid with a thinner interval (fewer initial states)."""
    ref = predictor(kind, cell, belief_cells, r0, delta, halfwidth=0.1, margin=0.0, belief_margin=0.0)
    ref.predict(ORIGIN, belief, TIMES)
    return raw_sets(ref, TIMES)


def test_belief_allowance_closed_form():
    el = np.array([0.0, 0.5, 1.5, -1.0])
    got = belief_allowance(0.6, el, 0.05, gamma=1.0)
    want = BELIEF_SAFETY * BELIEF_LAG_RATE * 0.6 * np.array([0.0, 0.5, 1.5, 0.0]) * 0.05
    np.testing.assert_allclose(got, want, rtol=1e-12)
    np.testing.assert_allclose(belief_allowance(0.6, el, 0.05, gamma=2.0), 2.0 * want, rtol=1e-12)
    np.testing.assert_allclose(belief_allowance(0.6, el, 0.05, gamma=0.0), 0.0)  # a belief that does not move


def test_the_allowance_moves_with_the_belief_rate():
    times = np.array([0.0, 1.0])
    grid = predictor("goal_directed", 0.25, 11, 0.2, 0.2).grid_for(ORIGIN, 1.0)
    frozen = predictor("goal_directed", 0.25, 11, 0.2, 0.2, gamma=0.0)
    assert np.all(frozen.belief_margins(grid, times) == 0.0)
    mixing = predictor("goal_directed", 0.25, 11, 0.2, 0.2, gamma=0.0,
                       intrinsic=reach.MixingToward((0.5, 0.5), 0.5))
    np.testing.assert_allclose(mixing.belief_margins(grid, times), [0.0, belief_allowance(0.6, 1.0, 0.1, 0.5)])


def test_belief_margins_of_a_prediction():
    times = np.array([3.0, 3.5, 4.0])
    pred = predictor("goal_directed", 0.25, 11, 0.2, 0.2)
    grid = pred.grid_for(ORIGIN, 1.0)
    np.testing.assert_allclose(pred.belief_margins(grid, times),
                               BELIEF_SAFETY * BELIEF_LAG_RATE * 0.6 * np.array([0.0, 0.5, 1.0]) * 0.1)
    fixed = predictor("goal_directed", 0.25, 11, 0.2, 0.2, belief_margin=0.3)
    np.testing.assert_allclose(fixed.belief_margins(grid, times), [0.0, 0.3, 0.3])


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf"), "wide", True, [0.1]])
def test_bad_belief_margin_is_a_model_error(value):
    with pytest.raises(reach.ModelError, match="belief_margin"):
        predictor("goal_directed", 0.25, 11, 0.2, 0.2, belief_margin=value)
    with pytest.raises(reach.ModelError, match="belief_lag_rate"):
        predictor("goal_directed", 0.25, 11, 0.2, 0.2, belief_lag_rate=value)


@pytest.mark.parametrize("config", shipped_configs(), ids=lambda c: c[0])
def test_shipped_configurations_contain_a_finer_reference(config):
    _, kind, cell, belief_cells, r0, delta = config
    belief = (0.5, 0.5)
    ref = reference(kind, cell, r0, delta, belief)
    occ = predictor(kind, cell, belief_cells, r0, delta).predict(ORIGIN, belief, TIMES)
    assert worst(ref, occ.sets) <= 1e-6


LONG = np.linspace(0.0, 3.0, 7)   # the scenarios' 3 s horizon, where the belief lag exceeds the xy margin


def long_case(belief_cells, halfwidth=0.2, **kw):
    """The two-goal model on the scenarios' 0.2 m cell over 3 s from belief (0.5, 0.5): (predictor, occupancy)."""
    pred = predictor("goal_directed", 0.2, belief_cells, 0.15, 0.2, halfwidth=halfwidth, **kw)
    return pred, pred.predict(ORIGIN, (0.5, 0.5), LONG)


@pytest.fixture(scope="module")
def long_reference():
    """Raw sets on 81 belief cells with the thinner interval +-0.1, and how far they moved from 41 cells."""
    pred, _ = long_case(81, halfwidth=0.1, margin=0.0)
    ref = raw_sets(pred, LONG)
    coarser, _ = long_case(41, halfwidth=0.1, margin=0.0)
    return ref, worst(ref, raw_sets(coarser, LONG))


def test_the_reference_converges_from_below(long_reference):
    # the last refinement step moves the reference by less than the allowance of 81 cells at T: the lag that
    # remains is covered by the safety factor of the coarser grids' allowances (and it is a lag: 81 cells stick
    # out of 41 cells, the convergence is from below)
    _, step = long_reference
    assert 0.0 < step < belief_allowance(0.6, 3.0, 1 / 80)


@pytest.mark.parametrize("belief_cells", [11, 15, 21, 31])
def test_coarse_belief_grids_contain_the_reference(long_reference, belief_cells):
    ref, _ = long_reference
    _, occ = long_case(belief_cells)
    assert worst(ref, occ.sets) <= 1e-6


@pytest.mark.parametrize("belief_cells", [21, 31])
def test_the_least_allowance_contains_the_reference(long_reference, belief_cells):
    ref, _ = long_reference
    _, occ = long_case(belief_cells, belief_estimate="least")
    assert worst(ref, occ.sets) <= 1e-6


@pytest.mark.parametrize("belief_cells", [11, 21])
def test_without_the_allowance_coarse_belief_grids_miss_the_reference(long_reference, belief_cells):
    # the xy margin alone (one cell) is not enough on a coarse belief grid: the set converges from below
    ref, _ = long_reference
    _, occ = long_case(belief_cells, belief_margin=0.0)
    assert worst(ref, occ.sets) > 0.02


def test_an_explicit_margin_is_the_whole_buffer():
    pred, _ = long_case(11, margin=0.0)
    assert np.all(pred.belief_margins(pred.last_solution.grid, LONG) == 0.0)


@pytest.mark.parametrize("prior", [0.5, 0.9])
def test_observed_heading_model_contains_monte_carlo_paths_at_15_belief_cells(prior):
    human = observed()
    belief = (prior, 1.0 - prior)
    pred = reach.BAFRSPredictor(human, delta=0.1, cell=0.25, belief_cells=15, r0=0.2)
    occ = pred.predict(ORIGIN, belief, TIMES)
    pos, _, info = reach.sample_delta_likely_paths(human, ORIGIN, belief, TIMES, 0.1, n=400,
                                                   rng=np.random.default_rng(3), initial_radius=0.2,
                                                   return_info=True)
    ok = info["valid"]
    assert ok.sum() >= 200
    for k, t in enumerate(TIMES):
        assert occ.contains(pos[ok, k], t).all(), f"a δ-likely path leaves the set at t = {t}"
