"""The BA-FRS run tables (reach.bafrs_tables.RunTables): with one belief axis, only the allowed headings' ratios, as
runs of consecutive headings, instead of every heading's and a mask.

The maximum is over the same float32 values, so H must equal that of the masked one-pass tables of before
(`MixtureTables.runs = False`) bit for bit: for one speed and a speed band, with an intrinsic belief change, where
no heading is δ-likely (one run of every heading), and for a person between two opposite goals, whose allowed
headings are two separate cones (two runs a cell, one of them wrapping round from the last heading to the first);
built from scratch, rebuilt by copying the kept cells' runs, and with the run arrays grown during a build. H itself
is checked against the definition (`reference_hamiltonian`, float64, tests/test_bafrs_kernel.py).
"""
import numpy as np
import pytest
from test_bafrs_kernel import reference_hamiltonian

import reach
from reach.bafrs_system import BAFRSSystem
from reach.bafrs_tables import MixtureTables, RunTables
from reach.beliefs import MixingToward


def one_speed_system(delta=0.1):
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (21, 19, 17))
    return BAFRSSystem(human, grid, delta, gamma=1.3, n_headings=72, intrinsic=MixingToward((0.3, 0.7), 0.4))


def speed_band_system():
    human = reach.RationalIrrationalHuman(sigma=0.4, speed=1.2, nominal_heading=0.3, min_speed=0.3)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (17, 21, 15))
    return BAFRSSystem(human, grid, 0.1, gamma=1.0, n_headings=48)


def opposite_goals_system():
    """Goals east and west of the grid, narrow headings: at a mixed belief two separate δ-likely cones, one of them
    round the heading ±π where the samples wrap."""
    human = reach.GoalDirectedHuman(goals=[(6.0, 0.0), (-6.0, 0.0)], speed=1.0, sigma=np.pi / 10)
    grid = reach.Grid((-1.0, -1.0, 0.0), (1.0, 1.0, 1.0), (11, 13, 15))
    return BAFRSSystem(human, grid, 0.2, gamma=1.0, n_headings=64)


SYSTEMS = {"one-speed": one_speed_system, "speed-band": speed_band_system,
           "no-heading-likely": lambda: one_speed_system(delta=50.0), "opposite-goals": opposite_goals_system}


def band_like_cells(grid, rng, n_runs=60):
    """Runs of consecutive flat indices (as a band gives them), sorted and unique."""
    starts = rng.choice(grid.size - 12, n_runs, replace=False)
    return np.unique(np.concatenate([np.arange(s, s + rng.integers(1, 12)) for s in starts])).astype(np.int64)


def costates(system, n, rng):
    return np.ascontiguousarray(rng.normal(size=(system.grid.ndim, n)) * np.array([[1.0], [1.0], [3.0]]))


def masked_and_runs(system):
    masked, runs = MixtureTables(system), MixtureTables(system)
    masked.runs = False
    return masked, runs


@pytest.mark.parametrize("name", sorted(SYSTEMS))
@pytest.mark.parametrize("parallel", [False, True])
def test_run_tables_give_the_masked_tables_hamiltonian_bit_for_bit(name, parallel):
    system = SYSTEMS[name]()
    rng = np.random.default_rng(5)
    masked, runs = masked_and_runs(system)
    previous = None
    for _ in range(3):  # built, then rebuilt on shifted cells (the kept cells' runs copied)
        cells = band_like_cells(system.grid, rng)
        if previous is not None:
            cells = np.unique(np.concatenate([previous[::2], cells]))
        p = costates(system, len(cells), rng)
        a = masked.hamiltonian(cells, p, parallel)
        b = runs.hamiltonian(cells, p, parallel)
        assert runs._built_runs and not masked._built_runs
        assert np.array_equal(a, b)
        assert runs.copied == masked.copied
        assert previous is None or runs.copied > 0
        previous = cells
    np.testing.assert_allclose(b, reference_hamiltonian(system, cells, p), rtol=0,
                               atol=1e-5 * max(np.abs(system.ev).max(), system.gamma) * 4)


def test_opposite_goals_have_two_runs_one_wrapping_and_match_the_definition():
    system = opposite_goals_system()
    cells = np.arange(system.grid.size, dtype=np.int64)
    p = costates(system, len(cells), np.random.default_rng(2))
    tables = MixtureTables(system)
    h = tables.hamiltonian(cells, p, False)
    _, RP, RS, RL, _, _ = tables._runs.tables
    nh = system.ev.shape[1]
    runs_per_cell = np.diff(RP)
    assert runs_per_cell.max() >= 2 and runs_per_cell.min() >= 1
    assert np.any(RS[:RP[-1]] + RL[:RP[-1]] > nh)  # a run round ±π
    # the runs hold exactly the allowed headings: those whose window-maximum mixture reaches δ
    masked = MixtureTables(system)
    masked.runs = False
    masked.hamiltonian(cells, p, False)
    counts = np.add.reduceat(RL[:RP[-1]], RP[:-1])
    assert np.array_equal(counts, masked.OK.sum(axis=1))
    np.testing.assert_allclose(h, reference_hamiltonian(system, cells, p), rtol=0, atol=4e-5)


def test_run_arrays_grown_during_a_build_give_the_same_tables():
    system = opposite_goals_system()
    cells = np.arange(system.grid.size, dtype=np.int64)
    p = costates(system, len(cells), np.random.default_rng(4))
    roomy, tight = MixtureTables(system), MixtureTables(system)
    a = roomy.hamiltonian(cells, p, False)
    tight._runs = RunTables(system)
    tight._runs.runs_per_cell = 0.01
    b = tight.hamiltonian(cells, p, False)
    assert tight._runs.regrown > 0 and roomy._runs.regrown == 0
    assert np.array_equal(a, b)


def test_switching_between_run_and_masked_tables_recomputes_them():
    system = one_speed_system()
    rng = np.random.default_rng(8)
    cells = band_like_cells(system.grid, rng)
    p = costates(system, len(cells), rng)
    tables = MixtureTables(system)
    a = tables.hamiltonian(cells, p, False)
    tables.runs = False
    b = tables.hamiltonian(cells, p, False)
    assert not tables._built_runs and tables.builds == 2 and tables.copied == 0
    tables.runs = True
    c = tables.hamiltonian(cells, p, False)
    assert tables._built_runs and tables.builds == 3
    assert np.array_equal(a, b) and np.array_equal(a, c)
