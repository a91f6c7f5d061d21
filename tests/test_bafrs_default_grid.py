"""The default belief grid of `reach.BAFRSPredictor` for two hypotheses (61 belief cells, a belief band of 15
cells): its narrow-band solve follows the full grid within 1/100 of a cell, where the band of 10 cells tuned on 41
belief cells does not (the belief slab's front spans more cells on the finer axis)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import reach
from reach.bafrs_defaults import band_belief_cells, default_band_settings

TIMES = np.linspace(0.0, 1.5, 16)


def front_distance_cells(grid, a, b) -> float:
    """The largest Hausdorff distance (cells) between the raw zero level sets of two solutions over the times."""
    A = reach.Occupancy.from_values(grid, TIMES, a, dims=(0, 1), margin=0.0)
    B = reach.Occupancy.from_values(grid, TIMES, b, dims=(0, 1), margin=0.0)
    return max(A.sets[k].hausdorff_distance(B.sets[k]) for k in range(1, len(TIMES))) / grid.spacing[0]


def test_the_belief_band_grows_with_the_belief_cells():
    assert [band_belief_cells(n) for n in (5, 21, 41, 61, 81, 161)] == [10, 10, 10, 15, 20, 40]
    assert default_band_settings(2, 61)["band"] == (7, 7, 15, 15)
    assert default_band_settings(1)["band"] == (7, 7, 10)


@pytest.fixture(scope="module")
def window_solves():
    """The paper's setting (two goals (2, +-2), sigma pi/4, δ 0.1, prior 0.5, 1.5 s) on the default window:
    the full grid, the default band and the band of 10 belief cells."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    default = reach.BAFRSPredictor(human, delta=0.1)
    settings = {"default": default.settings,
                "full": dataclasses.replace(default.settings, band=None, active_box=False),
                "band 10": dataclasses.replace(default.settings, band=(7, 7, 10))}
    out = {name: reach.BAFRSPredictor(human, delta=0.1, settings=s).solve((0.0, 0.0), (0.5, 0.5), TIMES,
                                                                          outputs="projection")
           for name, s in settings.items()}
    return default, out


def test_the_default_window_follows_the_full_grid_within_a_hundredth_of_a_cell(window_solves):
    default, out = window_solves
    grid = out["full"].grid
    assert grid.shape[2] == 61 and default.settings.band == (7, 7, 15)
    full = out["full"].projection()
    assert front_distance_cells(grid, full, out["default"].projection()) <= 0.01
    # the band tuned on 41 belief cells is not enough on 61: the reason the band scales with the belief cells
    assert front_distance_cells(grid, full, out["band 10"].projection()) > 0.01
    assert out["default"].stats["cells_updated"] < 0.6 * out["full"].stats["cells_updated"]   # 0.55 measured
