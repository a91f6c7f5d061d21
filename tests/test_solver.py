"""reach.solve against independent truths: exact sets, exact smooth solutions, Monte-Carlo samples.

None of the expected values below comes from the solver itself: disks of radius r0 + v t, translated
level sets l(x - c t), sampled trajectories of the Dubins car integrated in closed form.
"""
from functools import lru_cache

import numpy as np
import pytest
import shapely
from scipy.interpolate import RegularGridInterpolator
from shapely.geometry import Point

import reach
from reach import ConstantSpeedHuman, DubinsCarSystem, Grid, ReachError, Settings, SettingsError, solve

TIMES = np.linspace(0.0, 2.0, 21)


# -- helpers -------------------------------------------------------------------------------------------
def radii(geom, center=(0.0, 0.0)):
    """(inner, outer): distance from `center` to the nearest point of the boundary, and to the farthest vertex.

    For a set containing `center`, inner >= r  <=>  the disk of radius r lies inside; the farthest vertex
    gives the Hausdorff excess over a disk (the distance to a convex set is largest at a vertex).
    """
    c = Point(center)
    assert geom.contains(c)
    xy = shapely.get_coordinates(geom.boundary)
    return shapely.distance(c, geom.boundary), float(np.max(np.hypot(xy[:, 0] - center[0], xy[:, 1] - center[1])))


def iou_with_disk(geom, r, center=(0.0, 0.0)):
    disk = Point(center).buffer(r, quad_segs=256)
    return geom.intersection(disk).area / geom.union(disk).area


@lru_cache(maxsize=None)
def disk_solution(n, mode, scheme="weno5", integrator="rk3"):
    """The growing disk: speed 1, r0 = 0.1, on [-5, 5]^2 with n^2 points, to t = 2 s."""
    grid = Grid(lo=(-5, -5), hi=(5, 5), shape=(n, n))
    return solve(ConstantSpeedHuman(1.0), grid, grid.ball((0, 0), 0.1), TIMES,
                 Settings(scheme=scheme, integrator=integrator, mode=mode))


class Translation(reach.System):
    """A test system with a constant velocity field: z' = c, so H(p) = c . p and V(t, z) = l(z - c t).

    Written here, outside the package, to show that adding a system needs no solver edit.
    """

    ndim_min = 1

    def __init__(self, velocity):
        self.c = np.asarray(velocity, dtype=float)

    def dissipation(self, grid):
        return np.abs(self.c).reshape((grid.ndim,) + (1,) * grid.ndim)

    def hamiltonian(self, grid, box, t, p):
        h = np.zeros(p.shape[1:])
        for i, ci in enumerate(self.c):
            if ci != 0.0:
                h += ci * p[i]
        return h


def _periodic_interpolator(grid, values):
    """Trilinear interpolation of V on an (x, y, periodic heading) grid."""
    th = grid.axes[2]
    f = RegularGridInterpolator((grid.axes[0], grid.axes[1], np.r_[th, th[-1] + grid.spacing[2]]),
                                np.concatenate([values, values[:, :, :1]], axis=2))

    def at(states):
        q = np.array(states, dtype=float)
        q[:, 2] = (q[:, 2] - grid.lo[2]) % (grid.hi[2] - grid.lo[2]) + grid.lo[2]
        return f(q)
    return at


def dubins_rollout(start, duration, rng, speed, omega_max, dt=0.05, record=()):
    """Integrate the Dubins car exactly under random piecewise-constant turn rates.

    A quarter of the samples each: bang-bang (+-omega_max, random switches), uniform in [-omega_max, omega_max]
    (random switches), constant +-omega_max, straight then a hard turn. Returns {t: states} for t in record.
    """
    n = len(start)
    kind = np.arange(n) % 4
    switch_rate = rng.uniform(0.5, 4.0, n)
    om = np.select([kind == 0, kind == 1, kind == 2], [rng.choice([-omega_max, omega_max], n),
                                                        rng.uniform(-omega_max, omega_max, n),
                                                        rng.choice([-omega_max, omega_max], n)], 0.0)
    cur = np.array(start, dtype=float)
    out = {}
    steps = int(round(duration / dt))
    for k in range(steps):
        sw = rng.random(n) < switch_rate * dt
        om = np.where(sw & (kind == 0), rng.choice([-omega_max, omega_max], n), om)
        om = np.where(sw & (kind == 1), rng.uniform(-omega_max, omega_max, n), om)
        om = np.where((kind == 3) & (k == steps // 2), rng.choice([-omega_max, omega_max], n), om)
        x, y, th = cur.T
        straight = np.abs(om) < 1e-12
        ow = np.where(straight, 1.0, om)
        th1 = th + om * dt
        cur = np.stack([np.where(straight, x + speed * dt * np.cos(th), x + speed / ow * (np.sin(th1) - np.sin(th))),
                        np.where(straight, y + speed * dt * np.sin(th), y + speed / ow * (np.cos(th) - np.cos(th1))),
                        th1], axis=1)
        for t in record:
            if abs((k + 1) * dt - t) < 1e-9:
                out[t] = cur.copy()
    return out


# -- the growing disk ------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["set", "tube"])
@pytest.mark.parametrize("n", [101, 201])
def test_growing_disk_occupancy_contains_the_exact_disk_and_exceeds_it_by_at_most_a_cell(n, mode):
    sol = disk_solution(n, mode)
    dx = sol.grid.spacing[0]
    occ = sol.occupancy()  # default margin: one cell (set) / half a cell (tube)
    assert sol.values.shape == (21, n, n) and np.allclose(sol.times, TIMES)
    for k, t in enumerate(TIMES):
        exact = 0.1 + t
        inner, outer = radii(occ.sets[k])
        assert inner >= exact, f"t={t}: the occupancy misses the exact disk by {exact - inner:.4f} m"
        assert outer - exact <= 1.05 * dx, f"t={t}: the occupancy exceeds the exact disk by {outer - exact:.4f} m"
        assert occ.at(t).equals(occ.sets[k])


@pytest.mark.parametrize("mode", ["set", "tube"])
def test_growing_disk_raw_level_set_iou_at_201(mode):
    """IoU of the raw zero level set (margin 0) with the exact disk, at the final time (radius 2.1 m).

    The buffered occupancy is the safe one; its IoU is bounded by its margin (one or half a cell), so the IoU
    criterion is meaningful for the raw set, where it measures the scheme's accuracy.
    """
    sol = disk_solution(201, mode)
    raw = sol.occupancy(margin=0)
    assert iou_with_disk(raw.sets[-1], 2.1) >= 0.99
    assert iou_with_disk(raw.sets[10], 1.1) >= 0.98
    # the buffered occupancy: contains the disk, so its IoU is area(disk) / area(occupancy)
    margin = reach.default_margin(sol.grid, mode=mode)
    assert iou_with_disk(sol.occupancy().sets[-1], 2.1) >= (2.1 / (2.1 + margin)) ** 2


@pytest.mark.parametrize("mode", ["set", "tube"])
def test_growing_disk_front_error_shrinks_under_refinement(mode):
    """The raw front lags the exact one (the tiny initial set is under-resolved); the lag at t = 2 s converges
    at second order or better (measured: set 2.2 / 2.4, tube 1.7 / 2.2 between 51-101-201)."""
    lags = []
    for n in (51, 101, 201):
        inner, outer = radii(disk_solution(n, mode).occupancy(margin=0).sets[-1])
        assert outer <= 2.1 + 1e-3  # the raw set lies inside the exact disk: the schemes shrink fronts
        lags.append(2.1 - inner)
    lags = np.array(lags)
    orders = np.log2(lags[:-1] / lags[1:])
    assert np.all(lags > 0) and np.all(orders >= 1.5), (lags, orders)


def test_growing_disk_lower_order_schemes_converge_too():
    """First order and ENO2 lag more, but the lag still shrinks with the grid."""
    for scheme, integrator in (("first", "rk1"), ("eno2", "rk2")):
        lags = [2.1 - radii(disk_solution(n, "set", scheme, integrator).occupancy(margin=0).sets[-1])[0]
                for n in (101, 201)]
        assert 0 < lags[1] < 0.6 * lags[0], (scheme, lags)


def test_a_set_narrower_than_a_cell_can_vanish_in_set_mode_and_says_so():
    """r0 = 0.1 on a 0.2 m grid: one grid point inside. The Lax-Friedrichs dissipation raises the minimum of V
    at the kink faster than the first-order front spreads, so in set mode the set vanishes: a warning says so.
    In tube mode V never increases, so the set cannot vanish."""
    grid = Grid(lo=(-5, -5), hi=(5, 5), shape=(51, 51))
    l0 = grid.ball((0, 0), 0.1)
    with pytest.warns(reach.ReachWarning, match="vanished at t = 0.075"):  # after the first step
        sol = solve(ConstantSpeedHuman(1.0), grid, l0, TIMES, Settings(scheme="first", integrator="rk1"))
    assert sol.stats["empty_from"] == pytest.approx(0.075) and sol.occupancy().sets[-1].is_empty
    tube = solve(ConstantSpeedHuman(1.0), grid, l0, TIMES, Settings(scheme="first", integrator="rk1", mode="tube"))
    assert radii(tube.occupancy().sets[-1])[0] > 1.2  # far behind the exact 2.1 (first order, 2 cells across)


def test_front_reaching_the_boundary_stays_consistent():
    """The set grows out of a small domain: ghost cells extrapolate away from zero, so the set is the exact disk
    cut by the square (no spurious crossing at the edges)."""
    grid = Grid((-1, -1), (1, 1), (41, 41))
    sol = solve(ConstantSpeedHuman(1.0), grid, grid.ball((0, 0), 0.3), [0.0, 1.0])
    X, Y = grid.mesh()
    R = np.hypot(X, Y)
    inside = sol.values[-1] <= 0
    assert np.all(inside[R <= 1.3 - 0.1]) and not np.any(inside[R >= 1.3 + 0.1])
    assert inside[0, 20] and inside[20, -1] and not inside[0, 0] and not inside[-1, -1]


def test_active_box_gives_the_same_sets_as_the_full_grid():
    grid = Grid((-3, -3), (3, 3), (61, 61))
    l0 = grid.ball((0.5, -0.3), 0.4)
    a = solve(ConstantSpeedHuman(0.8), grid, l0, [0, 0.5, 1.5], Settings(active_box=True))
    b = solve(ConstantSpeedHuman(0.8), grid, l0, [0, 0.5, 1.5], Settings(active_box=False))
    near = np.abs(b.values) < 3 * grid.spacing[0]
    assert np.max(np.abs(a.values - b.values)[near]) < 1e-3 * grid.spacing[0]
    assert np.array_equal(a.values <= 0, b.values <= 0)
    assert a.stats["cells_updated"] < b.stats["cells_updated"]


def test_global_dissipation_matches_local_for_a_constant_bound():
    grid = Grid((-2, -2), (2, 2), (41, 41))
    l0 = grid.ball((0, 0), 0.3)
    a = solve(ConstantSpeedHuman(1.0), grid, l0, [0, 1.0], Settings(dissipation="local"))
    b = solve(ConstantSpeedHuman(1.0), grid, l0, [0, 1.0], Settings(dissipation="global"))
    np.testing.assert_allclose(a.values, b.values, atol=1e-12)


# -- a smooth problem with an exact solution: convergence orders ------------------------------------------
def _translation_errors(scheme, integrator, cfl, ns, velocity=(1.0, 0.5), T=1.0):
    errs = []
    for n in ns:
        grid = Grid((0, 0), (2 * np.pi, 2 * np.pi), (n, n), periodic=True)
        X, Y = grid.mesh()

        def l(x, y):
            return np.sin(x) + 0.5 * np.cos(2 * y)
        sol = solve(Translation(velocity), grid, l(X, Y), [0.0, T],
                    Settings(scheme=scheme, integrator=integrator, cfl=cfl))
        e = sol.values[-1] - l(X - velocity[0] * T, Y - velocity[1] * T)
        errs.append((np.abs(e).max(), np.abs(e).mean()))
    errs = np.array(errs)
    return np.log2(errs[:-1] / errs[1:])  # rows: refinements; columns: (L-inf, L1)


def test_first_order_converges_at_order_one():
    orders = _translation_errors("first", "rk1", 0.75, (20, 40, 80))
    assert np.all((orders > 0.85) & (orders < 1.2)), orders


def test_eno2_converges_at_order_two():
    orders = _translation_errors("eno2", "rk2", 0.75, (20, 40, 80))
    # L1 ~1.9-2.0; the max norm loses some order where the ENO stencil switches (at extrema), ~1.5
    assert np.all(orders[:, 1] > 1.8) and np.all(orders[:, 0] > 1.3), orders


def test_weno5_converges_at_high_order():
    # with RK3 at CFL 0.75 the time error (third order) is smaller than the space error on these grids: ~4.5
    orders = _translation_errors("weno5", "rk3", 0.75, (20, 40, 80))
    assert np.all(orders > 3.5), orders
    # with a small step the spatial order shows: ~4.8-5.0
    orders = _translation_errors("weno5", "rk3", 0.2, (20, 40, 80))
    assert np.all(orders > 4.5), orders


def test_weno5_order_along_every_axis_of_a_3d_grid():
    """The same kernel serves every axis: translation with a velocity along all three axes."""
    c = np.array([0.7, -0.4, 1.0])
    errs = []
    for n in (12, 24):
        grid = Grid((0, 0, 0), (2 * np.pi,) * 3, (n, n, n), periodic=True)
        X, Y, Z = grid.mesh()

        def l(x, y, z):
            return np.sin(x) + np.cos(y) + 0.5 * np.sin(z)
        sol = solve(Translation(c), grid, l(X, Y, Z), [0.0, 1.0], Settings(cfl=0.3))
        errs.append(np.abs(sol.values[-1] - l(X - c[0], Y - c[1], Z - c[2])).max())
    assert np.log2(errs[0] / errs[1]) > 4.0, errs


# -- backward mode ----------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["set", "tube"])
def test_backward_reachable_set_of_a_disk_is_the_disk_grown_by_v_t(mode):
    grid = Grid((-5, -5), (5, 5), (101, 101))
    times = np.linspace(0, 2, 5)
    sol = solve(ConstantSpeedHuman(0.8), grid, grid.ball((1.0, -0.5), 0.3), times,
                Settings(direction="backward", mode=mode))
    occ = sol.occupancy()
    for k, t in enumerate(times):
        exact = 0.3 + 0.8 * t
        inner, outer = radii(occ.sets[k], (1.0, -0.5))
        assert inner >= exact and outer - exact <= 1.05 * grid.spacing[0]


def test_backward_and_forward_agree_for_a_symmetric_system_but_not_for_a_drift():
    grid = Grid((-3, -3), (3, 3), (61, 61))
    l0 = grid.ball((0, 0), 0.5)
    fwd = solve(Translation((1.0, 0.0)), grid, l0, [0, 1.0], Settings(direction="forward")).values[-1]
    bwd = solve(Translation((1.0, 0.0)), grid, l0, [0, 1.0], Settings(direction="backward")).values[-1]
    X, Y = grid.mesh()
    # forward: the disk moved to +x; backward: the states that reach it, to -x
    assert fwd[np.argmin(np.abs(grid.axes[0] - 1.0)), 30] < 0 < fwd[np.argmin(np.abs(grid.axes[0] + 1.0)), 30]
    assert bwd[np.argmin(np.abs(grid.axes[0] + 1.0)), 30] < 0 < bwd[np.argmin(np.abs(grid.axes[0] - 1.0)), 30]
    np.testing.assert_allclose(bwd, fwd[::-1, :], atol=1e-9)


def test_dubins_backward_reachable_set_against_monte_carlo():
    """States from which some turn-rate history takes the car into a target disk at t = 1 s: every Monte-Carlo
    start that hits the target is inside the computed set; no computed state is farther than r + v t."""
    v, w, r, c = 1.0, 1.0, 0.5, np.array([1.0, 0.0])
    grid = Grid((-2.0, -2.0, -np.pi), (3.0, 2.0, np.pi), (51, 41, 40), periodic=(2,))
    sol = solve(DubinsCarSystem(v, w), grid, grid.ball(c, r, dims=(0, 1)), [0.0, 0.5, 1.0],
                Settings(direction="backward"))
    rng = np.random.default_rng(1)
    n = 20000
    start = np.stack([rng.uniform(-1.0, 2.5, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-np.pi, np.pi, n)], 1)
    X, Y, _ = grid.mesh()
    for k, T in ((1, 0.5), (2, 1.0)):
        end = dubins_rollout(start, T, rng, v, w, record=(T,))[T]
        hit = np.hypot(end[:, 0] - c[0], end[:, 1] - c[1]) <= r
        assert hit.sum() > 500
        V = _periodic_interpolator(grid, sol.values[k])(start[hit])
        assert V.max() <= 0.25 * grid.spacing.max(), V.max()
        inside = sol.values[k] <= 0
        assert np.hypot(X - c[0], Y - c[1])[inside].max() <= r + v * T + 0.25 * grid.spacing[0]


# -- the Dubins car forward, against Monte-Carlo samples ------------------------------------------------
@pytest.mark.slow
def test_dubins_forward_set_contains_monte_carlo_samples_and_is_not_much_larger():
    """In the 3-D state space. (The (x, y) projection misses the end points of the hardest-turning paths by up to
    4 cells at t = 1.5 s: the set's thin tip along the heading axis is smoothed away; see the README, section "Accuracy".)"""
    v, w, r0, th0 = 1.0, 1.0, 0.25, 0.3
    grid = Grid((-1.5, -2.0, -np.pi), (2.5, 2.0, np.pi), (61, 61, 40), periodic=(2,))
    l0 = np.maximum(grid.ball((0, 0), r0, dims=(0, 1)), grid.box([-th0], [th0], dims=(2,)))
    times = (0.5, 1.0, 1.5)
    sol = solve(DubinsCarSystem(v, w), grid, l0, (0.0,) + times)
    rng = np.random.default_rng(0)
    n = 6000
    rad, ang = r0 * np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
    start = np.stack([rad * np.cos(ang), rad * np.sin(ang), rng.uniform(-th0, th0, n)], 1)
    start[:8, 2] = np.repeat([-th0, th0], 4)  # include the extreme headings, turned hardest (kinds 0-3)
    samples = dubins_rollout(start, times[-1], rng, v, w, record=times)
    h = grid.spacing.max()
    raw = sol.occupancy(margin=0)
    for k, t in enumerate(times, start=1):
        pts = samples[t]
        V = _periodic_interpolator(grid, sol.values[k])(pts)
        # inside the computed set up to about one (largest) cell; measured max 0.45 / 0.70 / 0.87 h
        assert V.max() <= h, (t, V.max() / h)
        assert np.mean(V > 0) < 0.15
        # not much larger: nearly all of its (x, y) projection is within one cell of a sample
        cover = shapely.union_all(shapely.buffer(shapely.points(pts[:, :2]), grid.spacing[0], quad_segs=4))
        assert raw.sets[k].difference(cover).area <= 0.02 * raw.sets[k].area
        hull = shapely.convex_hull(shapely.multipoints(pts[:, :2]))
        assert raw.sets[k].area <= 1.2 * hull.area


def test_dubins_projection_is_a_minimum_over_heading():
    grid = Grid((-2, -2, -np.pi), (2, 2, np.pi), (41, 41, 24), periodic=(2,))
    l0 = np.maximum(grid.ball((0, 0), 0.3, dims=(0, 1)), grid.box([-0.5], [0.5], dims=(2,)))
    sol = solve(DubinsCarSystem(1.0, 1.0), grid, l0, [0.0, 0.5])
    occ = sol.occupancy(margin=0)
    manual = reach.contour_set(grid.axes[0], grid.axes[1], sol.values[-1].min(axis=2))
    assert occ.sets[-1].symmetric_difference(manual).area < 1e-9
    # the car drives along +x from heading ~0: the set moved forward
    assert occ.sets[-1].centroid.x > 0.3
    heading_occ = sol.occupancy(dims=(0, 2), margin=0)
    assert heading_occ.sets[-1].bounds[3] > 0.5 + 0.3  # headings spread by omega t


# -- bad input ----------------------------------------------------------------------------------------
@pytest.fixture
def small():
    grid = Grid((-1, -1), (1, 1), (21, 21))
    return grid, ConstantSpeedHuman(1.0), grid.ball((0, 0), 0.3)


def test_mismatched_shapes(small):
    grid, human, l0 = small
    with pytest.raises(ReachError, match=r"shape \(21, 20\) do not match the grid's shape \(21, 21\)"):
        solve(human, grid, l0[:, :20], [0, 1])


def test_nan_initial_values(small):
    grid, human, l0 = small
    bad = l0.copy()
    bad[3, 4] = np.nan
    with pytest.raises(ReachError, match=r"NaN or inf \(first at index \(3, 4\)\)"):
        solve(human, grid, bad, [0, 1])


@pytest.mark.parametrize("times", [[0, 1, 1], [0, 2, 1], [1, 0]])
def test_non_increasing_times(small, times):
    grid, human, l0 = small
    with pytest.raises(ReachError, match="strictly increasing"):
        solve(human, grid, l0, times)


def test_non_finite_times(small):
    grid, human, l0 = small
    with pytest.raises(ReachError, match="finite"):
        solve(human, grid, l0, [0, np.inf])


@pytest.mark.parametrize("cfl", [1.5, 0.0, -0.1, float("nan")])
def test_cfl_outside_zero_one(cfl):
    with pytest.raises(SettingsError, match=r"cfl must be in \(0, 1\]"):
        Settings(cfl=cfl)


@pytest.mark.parametrize("field, value, words", [
    ("scheme", "weno7", "unknown scheme 'weno7'"),
    ("integrator", "rk4", "unknown integrator 'rk4'"),
    ("mode", "union", "unknown mode 'union'"),
    ("direction", "sideways", "unknown direction 'sideways'"),
    ("dissipation", "none", "unknown dissipation 'none'"),
    ("box_margin", 2, "box_margin must be at least 6"),
])
def test_unknown_settings(field, value, words):
    with pytest.raises(SettingsError, match=words):
        Settings(**{field: value})
    assert issubclass(SettingsError, ReachError)


def test_other_bad_arguments(small):
    grid, human, l0 = small
    with pytest.raises(SettingsError, match="must be a reach.Settings"):
        solve(human, grid, l0, [0, 1], settings={"scheme": "weno5"})
    with pytest.raises(ReachError, match="must be a reach.Grid"):
        solve(human, (21, 21), l0, [0, 1])
    with pytest.raises(ReachError, match="needs a grid of at least 3 dimensions"):
        solve(DubinsCarSystem(1.0, 1.0), grid, l0, [0, 1])
    with pytest.raises(ReachError, match="speed must be a positive number"):
        ConstantSpeedHuman(-1.0)
    with pytest.raises(ReachError, match="control must be 'max'"):
        DubinsCarSystem(1.0, 1.0, control="best")

    class WrongShape(Translation):
        def hamiltonian(self, grid, box, t, p):
            return np.zeros(3)
    with pytest.raises(ReachError, match="WrongShape.hamiltonian returned shape"):
        solve(WrongShape((1.0, 0.0)), grid, l0, [0, 1])

    class NaNSystem(Translation):
        def hamiltonian(self, grid, box, t, p):
            return np.full(p.shape[1:], np.nan)
    with pytest.raises(ReachError, match="became NaN or infinite.*NaNSystem"):
        solve(NaNSystem((1.0, 0.0)), grid, l0, [0, 1])

    class BadBounds(Translation):
        def dissipation(self, grid):
            return -np.ones((grid.ndim, 1, 1))
    with pytest.raises(ReachError, match="negative or non-finite"):
        solve(BadBounds((1.0, 0.0)), grid, l0, [0, 1])
    with pytest.raises(ReachError, match="not an output time"):
        solve(human, grid, l0, [0, 1]).at(0.5)


# -- no recompilation -----------------------------------------------------------------------------------
def _signature_counts():
    from reach import schemes
    return {name: len(getattr(schemes, name).signatures)
            for name in ("lf_terms", "rk_update", "box_gather", "box_extent", "box_max", "lf_terms_parallel",
                         "rk_update_parallel", "box_gather_parallel", "box_extent_parallel")}


def test_new_parameters_grids_and_output_times_do_not_recompile():
    g2 = Grid((-2, -2), (2, 2), (31, 31))
    g3 = Grid((-2, -2, -np.pi), (2, 2, np.pi), (21, 21, 12), periodic=(2,))
    solve(ConstantSpeedHuman(1.0), g2, g2.ball((0, 0), 0.3), [0, 0.5])
    solve(DubinsCarSystem(1.0, 1.0), g3, g3.ball((0, 0), 0.4, dims=(0, 1)), [0, 0.2])
    before = _signature_counts()
    assert all(before[k] >= 1 for k in ("lf_terms", "rk_update", "box_gather", "box_extent"))
    g2b = Grid((-3, -1), (4, 2), (45, 27))  # a new grid of the same dimension
    for speed, times, s in ((0.37, [0, 0.1, 0.2, 0.7], Settings()),
                            (1.9, np.linspace(0, 1, 17), Settings(scheme="eno2", integrator="rk2", mode="tube")),
                            (0.8, [0.5, 1.0], Settings(scheme="first", integrator="rk1", direction="backward",
                                                       dissipation="global"))):
        solve(ConstantSpeedHuman(speed), g2b, g2b.ball((1, 0), 0.2), times, s)
    g3b = Grid((-1, -3, -np.pi), (3, 1, np.pi), (25, 19, 16), periodic=(2,))
    solve(DubinsCarSystem(0.6, 1.1), g3b, g3b.ball((0, 0), 0.5, dims=(0, 1)), [0, 0.3, 0.6], Settings(mode="tube"))
    # even a new number of dimensions shares the compiled kernels (they see flat arrays and strides)
    g4 = Grid((-1, -1, 0, 0), (1, 1, 1, 1), (11, 11, 6, 6))
    solve(ConstantSpeedHuman(1.0), g4, g4.ball((0, 0), 0.3, dims=(0, 1)), [0, 0.2])
    after = _signature_counts()
    assert {k: v for k, v in after.items() if k != "box_max"} == {k: v for k, v in before.items() if k != "box_max"}
    assert after["box_max"] <= 1


# -- small things ---------------------------------------------------------------------------------------
def test_default_margin_follows_the_grid_and_mode():
    grid = Grid((-5, -5, 0), (5, 5, 1), (101, 201, 5))
    assert reach.default_margin(grid) == pytest.approx(0.1)
    assert reach.default_margin(grid, mode="tube") == pytest.approx(0.05)
    assert reach.default_margin(grid, dims=(1, 2)) == pytest.approx(0.25)
    with pytest.raises(SettingsError):
        reach.default_margin(grid, mode="other")


def test_empty_initial_set_stays_empty():
    grid = Grid((-1, -1), (1, 1), (21, 21))
    sol = solve(ConstantSpeedHuman(1.0), grid, np.ones(grid.shape), [0, 0.5, 1.0])
    assert np.all(sol.values > 0)
    assert all(g.is_empty for g in sol.occupancy().sets)


def test_stats_and_output_times_land_exactly():
    grid = Grid((-2, -2), (2, 2), (41, 41))
    times = [0.0, 0.013, 0.5, 0.5001, 1.0]
    sol = solve(ConstantSpeedHuman(1.0), grid, grid.ball((0, 0), 0.3), times)
    assert np.array_equal(sol.times, times)
    st = sol.stats
    assert st["stages"] == 3 * st["steps"] and st["steps"] >= 4 and st["wall"] > 0
    np.testing.assert_array_equal(sol.at(0.5), sol.values[2])


@pytest.mark.slow  # compiles the parallel kernels (about 10 s with a cold cache)
def test_parallel_kernels_give_the_serial_results(monkeypatch):
    """Boxes of at least reach.solver.PARALLEL_MIN_CELLS cells use the parallel kernels: same numbers."""
    import reach.solver
    grid = Grid((-2, -2, -np.pi), (2, 2, np.pi), (31, 31, 16), periodic=(2,))
    l0 = np.maximum(grid.ball((0, 0), 0.4, dims=(0, 1)), grid.box([-0.5], [0.5], dims=(2,)))
    for mode in ("set", "tube"):
        serial = solve(DubinsCarSystem(1.0, 1.0), grid, l0, [0, 0.3, 0.6], Settings(mode=mode))
        monkeypatch.setattr(reach.solver, "PARALLEL_MIN_CELLS", 0)
        parallel = solve(DubinsCarSystem(1.0, 1.0), grid, l0, [0, 0.3, 0.6], Settings(mode=mode))
        monkeypatch.undo()
        np.testing.assert_allclose(parallel.values, serial.values, rtol=0, atol=1e-12)


def test_old_name_dubinscar_is_a_deprecated_alias_of_the_hj_system():
    import reach
    import reach.systems
    with pytest.warns(DeprecationWarning, match="reach.DubinsCarSystem"):
        assert reach.DubinsCar is DubinsCarSystem
    with pytest.warns(DeprecationWarning, match="reach.DubinsCarSystem"):
        assert reach.systems.DubinsCar is DubinsCarSystem
    assert "DubinsCar" not in reach.__all__ and "DubinsCarSystem" in reach.__all__
    with pytest.raises(AttributeError, match="no_such_name"):
        reach.no_such_name
    import safeplan
    assert safeplan.DubinsCar is not DubinsCarSystem      # the robot keeps its name


@pytest.mark.parametrize("ndim", [2, 3, 4])
def test_ghost_kernel_gives_the_numpy_ghost_layers(ndim):
    """reach.schemes.fill_ghosts_box (the solver's kernel) writes the ghost layers that fill_ghosts_axis (NumPy,
    written from the boundary rule) writes, on the lines through random boxes, along every axis, periodic or
    not, with values of both signs (the extrapolation's sign rule) and exact zeros."""
    from reach.schemes import GHOST, fill_ghosts_axis, fill_ghosts_box
    rng = np.random.default_rng(ndim)
    for _ in range(6):
        shape = tuple(int(n) for n in rng.integers(4, 9, ndim))
        padded = rng.normal(size=tuple(n + 2 * GHOST for n in shape))
        padded[rng.random(padded.shape) < 0.05] = 0.0
        lo = np.array([rng.integers(0, n - 1) for n in shape], dtype=np.int64)
        hi = np.array([rng.integers(lo[d] + 1, n + 1) for d, n in enumerate(shape)], dtype=np.int64)
        box = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi))
        strides = np.array([s // padded.itemsize for s in padded.strides], dtype=np.int64)
        for axis in range(ndim):
            for periodic in (False, True):
                want, got = padded.copy(), padded.copy()
                fill_ghosts_axis(want, axis, periodic, box)
                fill_ghosts_box(got.reshape(-1), strides, np.array(padded.shape, dtype=np.int64), lo, hi - lo,
                                axis, periodic)
                np.testing.assert_array_equal(got, want)
                assert not np.array_equal(got, padded)  # something was written
