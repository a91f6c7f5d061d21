"""The BA-FRS on its automatic window stays inside the exact reach disk where the window's edge is an inflow
boundary (the ghost layers' slope limited by the interior's).

A person at (2, 0) between the goals (2, 2) and (2, -2) (the misspecified-goal scenario at δ = 0.3, 1.5 s ahead,
0.2 m cells, 31 belief cells) can only head north or south: along x the set moves away from the window's west
and east edges, so values flow in from the ghost layers there. Extrapolating them with the edge's own slope
|V_0 - V_1| fed back on itself: the edge value grew exponentially (1.5 to 22 in 1.5 s), the kink next to it
pulled the values one cell inside below zero, and the set reached 1.8 cells outside the exact disk r0 + v t,
within two cells of the edge (`TruncatedPredictionError`). The exact full FRS is the independent truth: no node
with V <= 0 may lie farther than r0 + v t plus one cell from the measurement.
"""
from __future__ import annotations

import numpy as np

import reach
from reach.schemes import GHOST, GHOST_SLOPE_RATIO, fill_ghosts_axis, fill_ghosts_box


def misspecified_goal_predictor():
    """The predictor of the readme sweep's misspecified-goal episodes at δ = 0.3 (automatic window)."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    return reach.BAFRSPredictor(human, delta=0.3, gamma=1.0, cell=0.2, belief_cells=31, r0=0.15, on_edge="raise")


def test_person_between_goals_stays_inside_the_exact_reach_disk_on_the_automatic_window():
    pred = misspecified_goal_predictor()
    position, belief = (2.0, 0.0), (0.50676253, 0.49323747)
    times = 3.5 + np.arange(7) * 0.25
    occ = pred.predict(position, belief, times)          # raised TruncatedPredictionError at t = 5 s before
    assert occ.truncated_from is None
    sol = pred.solve(position, belief, times)            # the full values of the same prediction
    g = sol.grid
    X, Y = np.meshgrid(g.axes[0], g.axes[1], indexing="ij")
    radius = np.hypot(X - position[0], Y - position[1])
    for k, t in enumerate(times - times[0]):
        inside = (sol.values[k] <= 0).any(axis=2)
        assert inside.any()
        excess = radius[inside].max() - (pred.r0 + 0.6 * t)
        assert excess <= g.spacing[0] + 1e-9, f"set {excess:.3f} m outside the exact reach disk at t = {t} s"
    # the set keeps away from the window's x edges (where the fault was): 2 cells in on every side
    inside = (sol.values[-1] <= 0).any(axis=2)
    assert not inside[:3].any() and not inside[-3:].any()


def test_ghost_slope_is_limited_by_the_interior_slope():
    """A line whose edge value jumped (an inflow edge): the ghost layers continue GHOST_SLOPE_RATIO times the
    interior's step, not the jump, on both sides; a line whose step changes by less than that ratio at the edge
    (here a linear line, and steps 0.9 next to 0.5) is extrapolated with the edge's own step, as before."""
    k = np.arange(1, GHOST + 1)
    r = GHOST_SLOPE_RATIO
    cases = ((np.array([9.0, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 20.0]), 9.0 + r * 0.5 * k, 20.0 + r * 0.5 * k),
             (np.linspace(1.0, 4.5, 8), 1.0 + 0.5 * k, 4.5 + 0.5 * k),
             (np.array([1.9, 1.0, 0.5, 0.2, 0.4, 0.6, 1.1, 2.0]), 1.9 + 0.9 * k, 2.0 + 0.9 * k))
    for line, want_lo, want_hi in cases:
        padded = np.zeros(len(line) + 2 * GHOST)
        padded[GHOST:-GHOST] = line
        flat = padded.copy()
        fill_ghosts_axis(padded, 0, False)
        np.testing.assert_allclose(padded[:GHOST][::-1], want_lo)
        np.testing.assert_allclose(padded[-GHOST:], want_hi)
        fill_ghosts_box(flat, np.array([1], dtype=np.int64), np.array([len(flat)], dtype=np.int64),
                        np.array([0], dtype=np.int64), np.array([len(line)], dtype=np.int64), 0, False)
        np.testing.assert_allclose(flat, padded)
