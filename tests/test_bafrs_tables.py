"""The BA-FRS heading tables (reach.bafrs_tables.MixtureTables): the one-pass kernel and the incremental rebuild.

Both may only change how fast H is evaluated, not its value: the one-pass maximum over the headings (one belief
axis) against the separate loops of the general case, and tables rebuilt by copying the rows of the cells they
keep against tables computed from scratch, for one speed and for a speed band, with and without an intrinsic
belief change. The value of H itself is checked against its definition in tests/test_bafrs_kernel.py.
"""
import numpy as np
import pytest

import reach
from reach.bafrs_system import BAFRSSystem
from reach.bafrs_tables import MixtureTables
from reach.beliefs import MixingToward


def one_speed_system():
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (21, 19, 17))
    return BAFRSSystem(human, grid, 0.1, gamma=1.3, n_headings=72,
                       intrinsic=MixingToward((0.3, 0.7), 0.4))


def speed_band_system():
    human = reach.RationalIrrationalHuman(sigma=0.4, speed=1.2, nominal_heading=0.3, min_speed=0.3)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (17, 21, 15))
    return BAFRSSystem(human, grid, 0.1, gamma=1.0, n_headings=48)


def three_goal_system():
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0), (-2.0, 0.5)], speed=0.8, sigma=np.pi / 5)
    grid = reach.Grid((-1.5, -1.5, 0.0, 0.0), (1.5, 1.5, 1.0, 1.0), (9, 11, 7, 7))
    return BAFRSSystem(human, grid, 0.08, gamma=0.7, n_headings=40)


def band_like_cells(grid, rng, n_runs=60):
    """Runs of consecutive flat indices (as a band gives them), sorted and unique."""
    starts = rng.choice(grid.size - 12, n_runs, replace=False)
    return np.unique(np.concatenate([np.arange(s, s + rng.integers(1, 12)) for s in starts])).astype(np.int64)


@pytest.mark.parametrize("make", [one_speed_system, speed_band_system], ids=["one-speed", "speed-band"])
def test_one_pass_maximum_equals_the_separate_loops(make):
    system = make()
    rng = np.random.default_rng(11)
    cells = band_like_cells(system.grid, rng)
    p = np.ascontiguousarray(rng.normal(size=(system.grid.ndim, len(cells))))
    scale = max(np.abs(system.ev).max(), system.gamma) * 4.0
    fused, loops = MixtureTables(system), MixtureTables(system)
    loops.fused = False
    a = fused.hamiltonian(cells, p, parallel=False)
    b = loops.hamiltonian(cells, p, parallel=False)
    assert np.all(np.isfinite(a))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("make", [one_speed_system, speed_band_system, three_goal_system],
                         ids=["one-speed", "speed-band", "three-goals-4d"])
@pytest.mark.parametrize("parallel", [False, True])
def test_incremental_rebuild_copies_the_kept_rows_and_gives_the_fresh_tables(make, parallel):
    """A second set of cells that shares part of the first (shifted runs, some cells dropped, new ones added,
    then shuffled): the rows of the shared cells are copied, and H equals that of tables built from scratch."""
    system = make()
    rng = np.random.default_rng(12)
    first = band_like_cells(system.grid, rng)
    extra = band_like_cells(system.grid, rng, n_runs=20)
    second = np.union1d(first[len(first) // 4:], extra)
    second = second[rng.permutation(len(second))]  # unsorted cells are matched too
    third = first[::2].copy()  # matched against the unsorted second set
    tables = MixtureTables(system)
    fresh = MixtureTables(system)
    fresh.incremental = False
    previous = np.zeros(0, dtype=np.int64)
    for cells in (first, second, third):
        p = np.ascontiguousarray(rng.normal(size=(system.grid.ndim, len(cells))))
        got = tables.hamiltonian(cells, p, parallel)
        want = fresh.hamiltonian(cells, p, parallel)
        np.testing.assert_array_equal(got, want)
        assert tables.copied == len(np.intersect1d(cells, previous))
        assert previous.size == 0 or tables.copied > 0
        assert fresh.copied == 0
        previous = cells
    assert tables.builds == fresh.builds == 3

