"""The solver's step rate over the band (Settings(step_rate="band")) and WENO5 evaluated per cell interface.

References: the CFL bound recomputed with NumPy from the system's dissipation at the band's cells; the textbook
WENO5 combination written out here in plain Python; the per-cell evaluation of the kernel of before and the
full-grid solve.
"""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import reach
from reach import (
    ConstantSpeedHuman,
    DubinsCarSystem,
    Grid,
    Occupancy,
    Settings,
    SettingsError,
    solve,
)
from reach.solver import _Stepper
from reach.stencils import _weno5_pair


def weno5_textbook(v1, v2, v3, v4, v5):
    """Jiang-Peng WENO5 from five first differences, epsilon 1e-6 relative to the largest squared difference."""
    scale = max(v * v for v in (v1, v2, v3, v4, v5)) + 1e-300
    s = [(13 / 12) * (v1 - 2 * v2 + v3) ** 2 + 0.25 * (v1 - 4 * v2 + 3 * v3) ** 2,
         (13 / 12) * (v2 - 2 * v3 + v4) ** 2 + 0.25 * (v2 - v4) ** 2,
         (13 / 12) * (v3 - 2 * v4 + v5) ** 2 + 0.25 * (3 * v3 - 4 * v4 + v5) ** 2]
    a = [c / (sk / scale + 1e-6) ** 2 for c, sk in zip((0.1, 0.6, 0.3), s)]
    p = [v1 / 3 - 7 * v2 / 6 + 11 * v3 / 6, -v2 / 6 + 5 * v3 / 6 + v4 / 3, v3 / 3 + 5 * v4 / 6 - v5 / 6]
    return sum(ak * pk for ak, pk in zip(a, p)) / sum(a)


@settings(max_examples=300, deadline=None)
@given(v=st.lists(st.one_of(st.just(0.0), st.floats(1e-6, 1e3), st.floats(-1e3, -1e-6)), min_size=5, max_size=5),
       scale=st.sampled_from([1e-8, 1.0, 1e6]))
def test_weno5_pair_is_both_one_sided_combinations(v, scale):
    """D- at cell i + 1 and D+ at cell i from the same five differences, in opposite orders."""
    v = [x * scale for x in v]
    dm, dp = _weno5_pair(*v)
    bound = 1e-12 * max(max(abs(x) for x in v), 1e-300)
    assert abs(dm - weno5_textbook(*v)) <= bound
    assert abs(dp - weno5_textbook(*v[::-1])) <= bound


def test_weno5_per_interface_gives_the_per_cell_solution():
    """The solver with WENO5 per interface (the default) and per cell (as before): the same values to rounding, on
    a Dubins car (3-D, periodic contiguous axis) with the active box and with a band."""
    grid = Grid((-2, -2, -np.pi), (2, 2, np.pi), (31, 31, 24), periodic=(2,))
    l0 = grid.ball((0, 0), 0.5, dims=(0, 1))
    times = np.linspace(0.0, 0.6, 4)
    for s in (Settings(), Settings(band=6)):
        pairs = solve(DubinsCarSystem(1.0, 1.0), grid, l0, times, s)
        try:
            _Stepper.weno_pairs = False
            cells = solve(DubinsCarSystem(1.0, 1.0), grid, l0, times, s)
        finally:
            _Stepper.weno_pairs = True
        assert np.max(np.abs(pairs.values - cells.values)) <= 1e-11 * np.max(np.abs(cells.values))


def test_bad_step_rate_is_refused():
    with pytest.raises(SettingsError, match="'cells'"):
        Settings(band=6, step_rate="cells")


def _rate_field(system, grid):
    """sum_i alpha_i / dx_i (1/s) at every grid cell, flat, from the system's dissipation bounds."""
    alpha = np.broadcast_to(np.asarray(system.dissipation(grid), dtype=float), (grid.ndim,) + grid.shape)
    return sum(alpha[d] / grid.spacing[d] for d in range(grid.ndim)).reshape(-1)


def test_band_step_rate_keeps_every_updated_cell_within_the_cfl_bound():
    """With step_rate="band" every step satisfies dt * (sum_i alpha_i / dx_i) <= cfl at every cell the band
    updates, takes steps no shorter than the box's, and stays within 1/100 of a cell of the full grid."""
    grid = Grid((-3, -3, -np.pi), (3, 3, np.pi), (61, 61, 41), periodic=(2,))
    system = DubinsCarSystem(1.0, 1.0)
    l0 = grid.ball((0, 0), 0.5, dims=(0, 1))
    s = Settings(band=8, band_rebuild="front", step_rate="band")
    rate = _rate_field(system, grid)
    st_ = _Stepper(system, grid, s, l0)
    t, t_stop, checked = 0.0, 1.0, 0
    while t < t_stop:
        t_new = st_.step(t, t_stop)
        dt = t_new - t
        band_rate = rate[st_.band.cells].max()
        assert dt * band_rate <= s.cfl * (1 + 1e-12)
        if t_new < t_stop:  # not shortened to land on the output time
            assert dt >= s.cfl / rate.max() * (1 - 1e-12)
            checked += 1
        t = t_new
    assert checked > 10
    times = np.linspace(0.0, 1.0, 6)
    full = solve(system, grid, l0, times, Settings(active_box=False))
    band = solve(system, grid, l0, times, s)
    A = Occupancy.from_values(grid, times, full.values, margin=0.0)
    B = Occupancy.from_values(grid, times, band.values, margin=0.0)
    assert max(A.sets[k].hausdorff_distance(B.sets[k]) for k in range(1, 6)) / grid.spacing[0] <= 0.01


def test_band_step_rate_on_the_bafrs_takes_the_steps_of_the_box_to_rounding():
    """On the BA-FRS the band's largest rate is within a few percent of the box's: the same steps, and the same
    sets as with the box's rate to 1/100 of a cell."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    times = np.linspace(0.0, 1.5, 16)
    band = reach.BAFRSPredictor(human, delta=0.1)
    assert band.settings.step_rate == "band"
    box = reach.BAFRSPredictor(human, delta=0.1, settings=dataclasses.replace(band.settings, step_rate="box"))
    a = box.solve((0.0, 0.0), (0.5, 0.5), times)
    b = band.solve((0.0, 0.0), (0.5, 0.5), times)
    assert b.stats["steps"] <= a.stats["steps"]
    A = Occupancy.from_values(a.grid, times, a.values, margin=0.0)
    B = Occupancy.from_values(b.grid, times, b.values, margin=0.0)
    assert max(A.sets[k].hausdorff_distance(B.sets[k]) for k in range(1, 16)) / a.grid.spacing[0] <= 0.01


def test_a_vanishing_set_is_reported_at_the_same_time_with_the_band_step_rate():
    """Between rebuilds the band's step only checks whether the band still holds a cell with V <= 0: a set that
    vanishes is reported at the same step as with the box."""
    grid = Grid(lo=(-5, -5), hi=(5, 5), shape=(51, 51))
    l0 = grid.ball((0, 0), 0.1)
    times = np.linspace(0.0, 2.0, 21)
    found = {}
    for rate in ("box", "band"):
        with pytest.warns(reach.ReachWarning, match="vanished"):
            sol = solve(ConstantSpeedHuman(1.0), grid, l0, times,
                        Settings(scheme="first", integrator="rk1", band=6, step_rate=rate))
        found[rate] = sol.stats["empty_from"]
        assert sol.occupancy().sets[-1].is_empty
    assert found["band"] == pytest.approx(found["box"])
