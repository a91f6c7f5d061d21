"""The stencils' rows indexed directly (`reach.stencils._lf_row_indexed`, the default) against the body of before,
which takes array views of every run (`_lf_row_sliced`, `reach.solver._Stepper.indexed_rows = False`).

The two bodies are written separately, with the same arithmetic in the same order, so every solve must give the
same values bit for bit: every scheme (first order, ENO2, WENO5 per interface and per cell), on the active box and
on the narrow band, on a 2-D grid with constant dissipation bounds, a 3-D Dubins car with a periodic contiguous
axis and per-cell bounds, and the BA-FRS predictor's band. The solve itself is checked against the growing disk's
exact radius, so the shared stencils are not only self-consistent.
"""
import contextlib

import numpy as np
import pytest

import reach
from reach.grid import Grid
from reach.solver import Settings, _Stepper, solve
from reach.stencils import INDEXED_RUN_MAX
from reach.systems import ConstantSpeedHuman, DubinsCarSystem


@contextlib.contextmanager
def stepper(**flags):
    old = {k: getattr(_Stepper, k) for k in flags}
    for k, v in flags.items():
        setattr(_Stepper, k, v)
    try:
        yield
    finally:
        for k, v in old.items():
            setattr(_Stepper, k, v)


def both(system, grid, l0, times, settings, weno_pairs=True):
    with stepper(indexed_rows=True, weno_pairs=weno_pairs):
        new = solve(system, grid, l0, times, settings)
    with stepper(indexed_rows=False, weno_pairs=weno_pairs):
        old = solve(system, grid, l0, times, settings)
    return new, old


@pytest.mark.parametrize("scheme, weno_pairs", [("first", True), ("eno2", True), ("weno5", True), ("weno5", False)],
                         ids=["first", "eno2", "weno5-pairs", "weno5-per-cell"])
@pytest.mark.parametrize("band", [None, 5], ids=["box", "band"])
def test_disk_solve_is_the_same_bit_for_bit_and_grows_at_the_speed(scheme, weno_pairs, band):
    # rows of 61 cells: short enough for the indexed body on the box too (`reach.stencils.INDEXED_RUN_MAX`)
    assert 61 <= INDEXED_RUN_MAX
    grid = Grid((-2.0, -2.0), (2.0, 2.0), (81, 61))
    l0 = grid.ball((0.1, -0.2), 0.5)
    times = np.linspace(0.0, 0.8, 5)
    new, old = both(ConstantSpeedHuman(1.0), grid, l0, times, Settings(scheme=scheme, band=band), weno_pairs)
    assert np.array_equal(new.values, old.values)
    # the front of a disk growing at speed 1: radius 0.5 + t (the solver is right, not only unchanged)
    x, y = np.meshgrid(*grid.axes, indexing="ij")
    r = np.hypot(x - 0.1, y + 0.2)
    h = max(grid.spacing)
    near = np.abs(new.values[-1]) < 2 * h
    assert near.any()
    tol = {"first": 0.06, "eno2": 0.03, "weno5": 0.02}[scheme]
    assert np.max(np.abs(r[near] - 1.3)) < tol + 2 * h


@pytest.mark.parametrize("band", [None, 6], ids=["box", "band"])
def test_dubins_car_with_per_cell_bounds_is_the_same_bit_for_bit(band):
    grid = Grid((-2, -2, -np.pi), (2, 2, np.pi), (31, 31, 24), periodic=(2,))
    l0 = grid.ball((0, 0), 0.5, dims=(0, 1))
    times = np.linspace(0.0, 0.6, 4)
    new, old = both(DubinsCarSystem(1.0, 1.0), grid, l0, times, Settings(band=band))
    assert np.array_equal(new.values, old.values)
    assert np.isfinite(new.values).all() and (new.values[-1] <= 0).any()


def test_bafrs_predictor_band_is_the_same_bit_for_bit():
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    pred = reach.BAFRSPredictor(human, delta=0.1)
    times = np.linspace(0.0, 0.8, 5)
    with stepper(indexed_rows=True):
        new = pred.solve((0.0, 0.0), (0.5, 0.5), times).projection()
    with stepper(indexed_rows=False):
        old = pred.solve((0.0, 0.0), (0.5, 0.5), times).projection()
    assert np.array_equal(new, old)
    assert (new[-1] <= 0).any()
