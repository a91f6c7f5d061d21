"""The fast paths around the BA-FRS solve give the numbers of the NumPy code they replace.

- `reach.occupancy_from_grid.min_over_axes` against numpy's `min` (NaN rows included);
- `reach.padded_dissipation.padded_dissipation` (two Numba passes, into fresh arrays or ones kept from earlier
  solves) against its NumPy path (`fused=False`, the solver's code before), and its check of negative or
  non-finite bounds;
- the heading tables' merge of sorted cell lists and their two reused buffer sets against searchsorted and tables
  built from scratch, over a sequence of bands that grow, shrink and move;
- the paper-grid prediction with all of them against the same prediction on the old paths: the same polygons.
"""
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import reach
import reach.contours
import reach.padded_dissipation
import reach.solver
from reach.bafrs_system import BAFRSSystem
from reach.bafrs_tables import MixtureTables
from reach.occupancy_from_grid import min_over_axes
from reach.padded_dissipation import padded_dissipation
from reach.schemes import GHOST


@settings(max_examples=60, deadline=None)
@given(hnp.arrays(np.float64, hnp.array_shapes(min_dims=2, max_dims=4, min_side=1, max_side=6),
                  elements=st.floats(-5, 5) | st.just(np.nan) | st.just(-0.0)),
       st.integers(1, 3))
def test_min_over_trailing_axes_equals_numpy(values, k):
    k = min(k, values.ndim - 1)
    axes = tuple(range(values.ndim - k, values.ndim))
    np.testing.assert_array_equal(min_over_axes(values, axes), values.min(axis=axes))


def test_min_over_other_axes_falls_back_to_numpy():
    values = np.random.default_rng(3).normal(size=(3, 4, 5, 6))
    for axes in ((1,), (1, 3), (2, 3)):
        np.testing.assert_array_equal(min_over_axes(values, axes), values.min(axis=axes))
    f = np.asfortranarray(values)
    np.testing.assert_array_equal(min_over_axes(f, (2, 3)), values.min(axis=(2, 3)))


def padded_strides(shape):
    pshape = tuple(n + 2 * GHOST for n in shape)
    return pshape, np.array(np.zeros(pshape).strides, dtype=np.int64) // 8


@pytest.mark.parametrize("use_global", [False, True])
def test_padded_dissipation_equals_the_numpy_path(use_global):
    rng = np.random.default_rng(5)
    shape = (7, 6, 9)
    alpha = np.stack([rng.uniform(0.5, 0.7, shape), np.full(shape, 0.3), rng.uniform(0.0, 0.8, shape)])
    alpha[2, 0, 0, 0] = 0.0
    pshape, strides = padded_strides(shape)
    inv_dx = np.array([10.0, 8.0, 40.0])
    fast = padded_dissipation(alpha, pshape, strides, inv_dx, use_global, fused=True)
    slow = padded_dissipation(alpha, pshape, strides, inv_dx, use_global, fused=False)
    for a, b in zip(fast, slow):
        if a is None or isinstance(a, float):
            assert a == b
        else:
            np.testing.assert_array_equal(a, b)
    if not use_global:  # the constant axis 1 is no per-cell row, axes 0 and 2 are
        np.testing.assert_array_equal(fast[1], [0, -1, 1])
        # the rate field: sum_d alpha_d / dx_d at the cells, zero in the ghost cells
        rate = fast[3].reshape(pshape)
        inner = tuple(slice(GHOST, GHOST + n) for n in shape)
        np.testing.assert_allclose(rate[inner], np.tensordot(inv_dx, alpha, axes=1), rtol=1e-15)
        assert rate.sum() == pytest.approx(rate[inner].sum(), rel=1e-15)


def test_padded_dissipation_of_the_bafrs_system_equals_the_numpy_path():
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (21, 19, 17))
    alpha = np.asarray(BAFRSSystem(human, grid, 0.1).dissipation(grid), dtype=float)
    pshape, strides = padded_strides(grid.shape)
    inv_dx = 1.0 / np.asarray(grid.spacing)
    fast = padded_dissipation(alpha, pshape, strides, inv_dx, False, fused=True)
    slow = padded_dissipation(alpha, pshape, strides, inv_dx, False, fused=False)
    assert fast[4] is None and slow[4] is None
    for a, b in zip(fast[:4], slow[:4]):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("bad", [-1e-9, np.nan, np.inf])
@pytest.mark.parametrize("fused", [True, False])
def test_padded_dissipation_rejects_negative_and_non_finite_bounds(bad, fused):
    alpha = np.full((2, 5, 4), 0.5)
    alpha[1, 3, 2] = bad
    pshape, strides = padded_strides((5, 4))
    assert padded_dissipation(alpha, pshape, strides, np.ones(2), False, fused) is None


def test_solver_rejects_negative_bounds_by_name():
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (11, 11, 9))
    system = BAFRSSystem(human, grid, 0.1)
    good = system.dissipation
    system.dissipation = lambda g: -np.asarray(good(g))
    with pytest.raises(reach.ReachError, match="BAFRSSystem.dissipation gave negative"):
        reach.solve(system, grid, grid.ball((0.0, 0.0, 0.5), 0.3), [0.0, 0.1])


@settings(max_examples=80, deadline=None)
@given(st.sets(st.integers(0, 400), max_size=120), st.sets(st.integers(0, 400), min_size=1, max_size=120))
def test_merge_match_equals_searchsorted(old, new):
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    system = BAFRSSystem(human, reach.Grid((-1.0, -1.0, 0.0), (1.0, 1.0, 1.0), (9, 9, 7)), 0.1, n_headings=8)
    old = np.array(sorted(old), dtype=np.int64)
    new = np.array(sorted(new), dtype=np.int64)
    merged, searched = MixtureTables(system), MixtureTables(system)
    searched.merge = False
    for t in (merged, searched):
        t.cells = old
    want = np.full(len(new), -1)
    for c, g in enumerate(new):
        hit = np.flatnonzero(old == g)
        if len(hit):
            want[c] = hit[0]
    np.testing.assert_array_equal(merged._match(new), want)
    np.testing.assert_array_equal(searched._match(new), want)
    assert merged.copied == searched.copied == int(np.count_nonzero(want >= 0))


def test_reused_buffers_give_the_fresh_tables_over_moving_bands():
    """Bands that grow, shrink, move and come back (sorted, as the solver's): the tables written into the two
    reused buffer sets give exactly the H of tables computed from scratch, and the kept rows are copied."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (21, 19, 17))
    system = BAFRSSystem(human, grid, 0.1, gamma=1.3, n_headings=72)
    rng = np.random.default_rng(8)
    base = np.arange(grid.size, dtype=np.int64)
    bands = [base[1000:1400], base[1100:2600], base[900:1300], base[1200:5200:3], base[1000:1400], base[0:0] + 7]
    tables, fresh = MixtureTables(system), MixtureTables(system)
    fresh.incremental = False
    previous = np.zeros(0, dtype=np.int64)
    for cells in bands:
        cells = np.ascontiguousarray(cells)
        p = np.ascontiguousarray(rng.normal(size=(grid.ndim, len(cells))))
        np.testing.assert_array_equal(tables.hamiltonian(cells, p, False), fresh.hamiltonian(cells, p, False))
        assert tables.copied == len(np.intersect1d(cells, previous))
        previous = cells
    assert tables.builds == len(bands)


def coordinates(occ):
    return [shapely.get_coordinates(g) for g in occ.sets]


def test_paper_grid_prediction_equals_the_old_paths(monkeypatch):
    """The paper's setting on its 81 x 81 x 41 grid: the default fast paths and the NumPy code of before give the
    same polygons, vertex for vertex."""
    import reach.occupancy_from_grid as ofg

    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-4.0, -4.0, 0.0), (4.0, 4.0, 1.0), (81, 81, 41))
    times = np.linspace(0.0, 1.5, 16)
    new = reach.BAFRSPredictor(human, delta=0.1, grid=grid).predict((0.0, 0.0), (0.5, 0.5), times)
    old_pred = reach.BAFRSPredictor(human, delta=0.1, grid=grid)
    tables = old_pred.system_for(old_pred.grid_for((0.0, 0.0), 1.5))._tables
    tables.merge = False
    monkeypatch.setattr(reach.solver._Stepper, "fused_setup", False)
    monkeypatch.setattr(ofg, "min_over_axes", lambda values, axes: values.min(axis=axes))
    monkeypatch.setattr(reach.contours, "DIRECT_GENERATOR", False)
    old = old_pred.predict((0.0, 0.0), (0.5, 0.5), times)
    assert old_pred.last_timing["band_rebuilds"] > 3
    assert new.sets[-1].area > 2.0
    for a, b in zip(coordinates(new), coordinates(old)):
        np.testing.assert_array_equal(a, b)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31), st.integers(2, 30), st.integers(2, 30), st.floats(-0.5, 0.5))
def test_direct_contour_generator_gives_contour_generators_contours(seed, nx, ny, level):
    """The serial generator built directly (finite fields) against `contourpy.contour_generator`: the same points
    and offsets."""
    from reach import contours

    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.uniform(0.1, 1.0, nx))
    y = np.cumsum(rng.uniform(0.1, 1.0, ny))
    zt = np.ascontiguousarray(rng.normal(size=(ny, nx)))
    fast = contours._filled(x, y, zt, float(zt.min() - 1.0), level)
    contours.DIRECT_GENERATOR = False
    try:
        slow = contours._filled(x, y, zt, float(zt.min() - 1.0), level)
    finally:
        contours.DIRECT_GENERATOR = True
    assert len(fast[0]) == len(slow[0])
    for a, b in zip(fast[0] + fast[1], slow[0] + slow[1]):
        np.testing.assert_array_equal(a, b)


def test_contour_set_of_a_field_with_inf_still_goes_through_contour_generator():
    x = y = np.linspace(-1.0, 1.0, 21)
    z = np.hypot(*np.meshgrid(x, y, indexing="ij")) - 0.5
    z[0, 0] = np.inf
    g = reach.contours.contour_set(x, y, z)
    assert g.area == pytest.approx(np.pi * 0.25, rel=0.03)


@pytest.mark.parametrize("runs", [False, True], ids=["masked-tables", "run-tables"])
def test_an_interrupted_rebuild_does_not_write_into_the_current_tables(monkeypatch, runs):
    """A rebuild that fails half-way leaves the current tables where they are: the next rebuild still writes into
    the other buffer set, and H stays that of tables computed from scratch (the masked tables of every heading and
    the run tables of the allowed ones, `reach.bafrs_tables.RunTables`)."""
    import reach.bafrs_tables as bt

    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (21, 19, 17))
    system = BAFRSSystem(human, grid, 0.1, n_headings=72)
    tables, fresh = MixtureTables(system), MixtureTables(system)
    fresh.incremental = False
    tables.runs = fresh.runs = runs
    rng = np.random.default_rng(4)
    first, second, third = np.arange(1000, 3000), np.arange(1200, 3300), np.arange(1100, 3600)
    p = np.ascontiguousarray(rng.normal(size=(3, len(first))))
    tables.hamiltonian(first, p, False)

    def fail(*args):
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(bt, "run_tables" if runs else "mixture_tables", fail)
        with pytest.raises(KeyboardInterrupt):
            tables.hamiltonian(second, np.zeros((3, len(second))), False)
    p = np.ascontiguousarray(rng.normal(size=(3, len(third))))
    np.testing.assert_array_equal(tables.hamiltonian(third, p, False), fresh.hamiltonian(third, p, False))


def test_padded_pool_reuses_arrays_and_their_old_interior_never_shows():
    """Arrays kept from an earlier solve (their interior holding that solve's bounds) give the same arrays as
    fresh zeros: the fill overwrites every grid cell, the ghost cells stay zero."""
    from reach.padded_dissipation import PaddedPool

    rng = np.random.default_rng(11)
    shape = (7, 6, 9)
    pshape, strides = padded_strides(shape)
    inv_dx = np.array([10.0, 8.0, 40.0])
    pool = PaddedPool()
    first = padded_dissipation(rng.uniform(0.1, 0.9, (3,) + shape), pshape, strides, inv_dx, False, pool=pool)
    pool.give(first[2], pshape)
    pool.give(first[3].reshape(1, -1), pshape)
    assert pool.kept_bytes() == first[2].nbytes + first[3].nbytes
    alpha = rng.uniform(0.1, 0.9, (3,) + shape)
    again = padded_dissipation(alpha, pshape, strides, inv_dx, False, pool=pool)
    assert again[2] is first[2] and np.shares_memory(again[3], first[3])  # the kept arrays, reused
    assert pool.kept_bytes() == 0
    fresh = padded_dissipation(alpha, pshape, strides, inv_dx, False, fused=False)
    for a, b in zip(again[:4], fresh[:4]):
        np.testing.assert_array_equal(a, b)
    # another padded shape never gets them; nor is more than max_bytes kept
    pool.give(again[2], pshape)
    assert pool.take(3, (pshape[0], pshape[2], pshape[1])) is not again[2]
    small = PaddedPool(max_bytes=again[2].nbytes - 1)
    small.give(again[2], pshape)
    assert small.kept_bytes() == 0


def test_repeated_solves_with_pooled_arrays_give_the_same_values():
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (21, 19, 17))
    other = reach.Grid((-2.0, -2.0, 0.0), (2.0, 2.0, 1.0), (19, 21, 17))  # the same padded size, other layout
    times = np.linspace(0.0, 0.5, 3)

    def run(g):
        system = BAFRSSystem(human, g, 0.1)
        l0 = np.maximum(g.ball((0.0, 0.0), 0.4, dims=(0, 1)), np.abs(g.axes[2] - 0.5)[None, None, :] - 0.3)
        return reach.solve(system, g, l0, times, reach.Settings(integrator="rk2")).values

    reach.padded_dissipation.PADDED_POOL.clear()
    first = run(grid)
    assert reach.padded_dissipation.PADDED_POOL.kept_bytes() > 0  # the finished solve gave its arrays back
    run(other)
    np.testing.assert_array_equal(run(grid), first)
