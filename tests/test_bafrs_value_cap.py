"""The BA-FRS on a fine belief axis stays inside the exact reach disk (the initial values' cap).

The set of a person walking at most v m/s from a disk of radius r0 lies inside the disk of radius r0 + v t (the
exact full FRS): a zero level set outside it by more than a cell is a numerical fault. On the belief-resolution
study's reference configuration (two goals, tube mode, prior 0.9, 0.2 m cells, 161 belief cells +-0.1) the narrow
band's corner next to a goal became unstable without the cap: the set jumped 12 cells outside the disk at 1 s and
reached the window's edge.
"""
from __future__ import annotations

import numpy as np
import pytest

import reach


def study_reference(**kw):
    """The study's 161-belief-cell reference predictor (tube mode, margin 0), on a window that holds the goal
    (2, -2) within a 1 s horizon (pad 1.9 m: the 3 s window of the study)."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    settings = reach.Settings(scheme="weno5", integrator="rk2", mode="tube", dissipation="local", box_margin=8,
                              **reach.bafrs.default_band_settings(1))
    return reach.BAFRSPredictor(human, delta=0.2, gamma=1.0, cell=0.2, belief_cells=161, belief_halfwidth=0.1,
                                r0=0.15, pad=1.9, margin=0.0, belief_margin=0.0, settings=settings, **kw)


def test_fine_belief_reference_never_leaves_the_exact_reach_disk():
    """Every node with V <= 0 (over the belief axis) lies within r0 + v t + one cell of the start, at every output
    time, and the prediction is not truncated (on_edge="raise" does not raise)."""
    pred = study_reference(on_edge="raise")
    times = np.linspace(0.0, 1.0, 5)
    pred.predict((0.0, 0.0), (0.9, 0.1), times)
    sol = pred.last_solution
    g = sol.grid
    X, Y = np.meshgrid(g.axes[0], g.axes[1], indexing="ij")
    radius = np.hypot(X, Y)
    for k, t in enumerate(times):
        inside = (sol.values[k] <= 0).any(axis=2)
        assert inside.any()
        excess = radius[inside].max() - (pred.r0 + 0.6 * t)
        assert excess <= g.spacing[0] + 1e-9, (t, excess)


def test_initial_values_are_capped_only_beyond_the_band(monkeypatch):
    """The cap is VALUE_CAP_CELLS (x, y) cells, and it leaves every initial value below it as it was: the initial
    set and the values near it are the uncapped ones."""
    pred = study_reference()
    grid = pred.grid_for(np.zeros(2), 1.0)
    cap = pred.value_cap(grid)
    assert cap == pytest.approx(reach.bafrs.VALUE_CAP_CELLS * 0.2)
    belief = np.array([0.9, 0.1])
    capped = pred.initial_values(grid, np.zeros(2), belief)
    monkeypatch.setattr(reach.BAFRSPredictor, "value_cap", lambda self, grid: np.inf)
    uncapped = pred.initial_values(grid, np.zeros(2), belief)
    assert uncapped.max() > 3 * cap        # the belief box's term: 25.5 m on 161 belief cells
    np.testing.assert_array_equal(capped, np.minimum(uncapped, cap))
    assert np.array_equal(capped <= 0, uncapped <= 0) and (capped <= 0).any()
