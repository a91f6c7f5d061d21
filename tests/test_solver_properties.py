"""Properties of reach.solve that hold for any problem (hypothesis; few, small examples so they stay fast)."""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import reach
from reach import ConstantSpeedHuman, DubinsCarSystem, Grid, Settings, solve

FAST = settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])

schemes = st.sampled_from(["first", "eno2", "weno5"])
integrators = st.sampled_from(["rk1", "rk2", "rk3"])
directions = st.sampled_from(["forward", "backward"])
modes = st.sampled_from(["set", "tube"])


class PlanarHuman(reach.System):
    """ConstantSpeedHuman on any two axes of the grid (the others inert), written outside the package."""

    ndim_min = 2

    def __init__(self, speed, axes=(0, 1)):
        self.speed, self.axes = float(speed), tuple(axes)

    def dissipation(self, grid):
        a = np.zeros((grid.ndim,) + (1,) * grid.ndim)
        a[list(self.axes)] = self.speed
        return a

    def hamiltonian(self, grid, box, t, p):
        return self.speed * np.sqrt(p[self.axes[0]] ** 2 + p[self.axes[1]] ** 2)


@FAST
@given(speed=st.floats(0.2, 1.5), cx=st.floats(-0.5, 0.5), cy=st.floats(-0.5, 0.5), r=st.floats(0.15, 0.6),
       scheme=schemes, integrator=integrators, direction=directions, dubins=st.booleans())
def test_tube_mode_only_grows(speed, cx, cy, r, scheme, integrator, direction, dubins):
    s = Settings(scheme=scheme, integrator=integrator, mode="tube", direction=direction)
    if dubins:
        grid = Grid((-2, -2, -np.pi), (2, 2, np.pi), (25, 25, 16), periodic=(2,))
        l0 = np.maximum(grid.ball((cx, cy), r, dims=(0, 1)), grid.box([-0.5], [0.5], dims=(2,)))
        sol = solve(DubinsCarSystem(speed, 1.0), grid, l0, [0, 0.2, 0.5, 0.8], s)
    else:
        grid = Grid((-2, -2), (2, 2), (31, 31))
        sol = solve(ConstantSpeedHuman(speed), grid, grid.ball((cx, cy), r), [0, 0.2, 0.5, 0.8], s)
    assert np.all(np.diff(sol.values, axis=0) <= 1e-12)
    sets = sol.values <= 0
    assert np.all(sets[1:] >= sets[:-1])  # each set contains the previous ones


@FAST
@given(ox=st.floats(-50, 50), oy=st.floats(-50, 50), speed=st.floats(0.3, 1.2), scheme=schemes, mode=modes,
       direction=directions)
def test_results_do_not_depend_on_the_grid_origin(ox, oy, speed, scheme, mode, direction):
    grid = Grid((-2, -2), (2, 2), (31, 31))
    moved = grid.shifted((ox, oy))
    s = Settings(scheme=scheme, mode=mode, direction=direction)
    a = solve(ConstantSpeedHuman(speed), grid, grid.ball((0.3, -0.2), 0.4), [0, 0.5, 1.0], s)
    b = solve(ConstantSpeedHuman(speed), moved, moved.ball((0.3 + ox, -0.2 + oy), 0.4), [0, 0.5, 1.0], s)
    near = np.abs(a.values) < 4 * grid.spacing[0]
    assert np.max(np.abs(a.values - b.values)[near]) < 1e-9 * max(1.0, abs(ox), abs(oy))
    # the occupancies are the same shapes, moved
    pa, pb = a.occupancy().sets[-1], b.occupancy().sets[-1]
    assert abs(pa.area - pb.area) < 1e-6 and abs(pa.centroid.x + ox - pb.centroid.x) < 1e-6


@FAST
@given(extra=st.lists(st.floats(0.01, 0.99), min_size=1, max_size=6, unique=True), scheme=schemes, mode=modes)
def test_results_at_a_time_do_not_depend_on_the_other_output_times(extra, scheme, mode):
    grid = Grid((-2, -2), (2, 2), (41, 41))
    h = grid.spacing[0]
    s = Settings(scheme=scheme, mode=mode)
    l0 = grid.ball((0.2, -0.1), 0.35)
    a = solve(ConstantSpeedHuman(0.9), grid, l0, [0.0, 1.0], s)
    times = np.unique(np.r_[0.0, np.round(extra, 6), 1.0])
    b = solve(ConstantSpeedHuman(0.9), grid, l0, times, s)
    near = np.abs(a.values[-1]) < 3 * h
    # different step sequences (each output time shortens one step): truncation-size differences only
    assert np.max(np.abs(a.values[-1] - b.values[-1])[near]) < 0.15 * h
    assert a.occupancy(margin=0).sets[-1].hausdorff_distance(b.occupancy(margin=0).sets[-1]) < 0.05 * h


@FAST
@given(axis=st.integers(0, 2), n_inert=st.integers(5, 9), speed=st.floats(0.3, 1.2), scheme=schemes,
       integrator=integrators, mode=modes, direction=directions)
def test_2d_and_the_same_problem_lifted_to_3d_agree(axis, n_inert, speed, scheme, integrator, mode, direction):
    """The inert axis may be first, middle or last: every slice along it equals the 2-D solution."""
    g2 = Grid((-2, -1.5), (2, 1.5), (33, 27))
    lo, hi, shape = list(g2.lo), list(g2.hi), list(g2.shape)
    lo.insert(axis, -1.0)
    hi.insert(axis, 1.0)
    shape.insert(axis, n_inert)
    g3 = Grid(lo, hi, shape)
    planar = tuple(d for d in range(3) if d != axis)
    s = Settings(scheme=scheme, integrator=integrator, mode=mode, direction=direction)
    times = [0.0, 0.3, 0.9]
    a = solve(ConstantSpeedHuman(speed), g2, g2.ball((0.4, -0.3), 0.35), times, s)
    b = solve(PlanarHuman(speed, planar), g3, g3.ball((0.4, -0.3), 0.35, dims=planar), times, s)
    for k in range(n_inert):
        sl = [slice(None)] * 4
        sl[axis + 1] = k
        np.testing.assert_allclose(b.values[tuple(sl)], a.values, atol=1e-12)
    occ3 = b.occupancy(dims=planar)
    occ2 = a.occupancy()
    assert occ3.sets[-1].symmetric_difference(occ2.sets[-1]).area < 1e-9
