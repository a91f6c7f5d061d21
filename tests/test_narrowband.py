"""The narrow band (reach.Settings(band=w)) against the full grid, and the band itself against scipy's dilation.

The full-grid solve (active_box=False) is the independent reference: the band may only change which cells are
updated, so its zero level set must match the full grid's to a small fraction of a cell.
"""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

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
from reach.narrowband import BAND_SLOPE_RATIO, Band
from reach.schemes import GHOST
from reach.solver import _Stepper

TIMES = np.linspace(0.0, 2.0, 21)


def front_shift_cells(grid, times, a, b, dims=(0, 1)):
    """Largest Hausdorff distance (in cells) between the raw zero level sets of two solutions, over the times."""
    A = Occupancy.from_values(grid, times, a, dims=dims, margin=0.0)
    B = Occupancy.from_values(grid, times, b, dims=dims, margin=0.0)
    return max(A.sets[k].hausdorff_distance(B.sets[k]) for k in range(1, len(times))) / grid.spacing[dims[0]]


@pytest.mark.parametrize("mode", ["set", "tube"])
def test_growing_disk_band_matches_the_full_grid(mode):
    grid = Grid((-5, -5), (5, 5), (101, 101))
    l0 = grid.ball((0, 0), 0.1)
    full = solve(ConstantSpeedHuman(1.0), grid, l0, TIMES, Settings(mode=mode, active_box=False))
    band = solve(ConstantSpeedHuman(1.0), grid, l0, TIMES, Settings(mode=mode, band=12, box_margin=20))
    assert band.stats["band_rebuilds"] > 0
    assert band.stats["cells_updated"] < 0.5 * full.stats["cells_updated"]
    assert front_shift_cells(grid, TIMES, full.values, band.values) <= 0.01


def test_dubins_band_on_a_periodic_axis_matches_the_full_grid():
    """The band wraps around the periodic heading axis (a set spanning every heading)."""
    grid = Grid((-3, -3, -np.pi), (3, 3, np.pi), (61, 61, 41), periodic=(2,))
    l0 = grid.ball((0, 0), 0.5, dims=(0, 1))
    times = np.linspace(0.0, 1.0, 6)
    full = solve(DubinsCarSystem(1.0, 1.0), grid, l0, times, Settings(active_box=False))
    band = solve(DubinsCarSystem(1.0, 1.0), grid, l0, times, Settings(band=8))
    assert front_shift_cells(grid, times, full.values, band.values) <= 0.01


PAPER_GRID = Grid((-4.0, -4.0, 0.0), (4.0, 4.0, 1.0), (81, 81, 41))


@pytest.mark.parametrize("grid", [None, PAPER_GRID], ids=["window", "paper-grid"])
def test_bafrs_default_band_is_within_a_hundredth_of_a_cell_of_the_full_grid(grid):
    """The BA-FRS predictor's default settings (the per-axis narrow band of reach.bafrs.default_band_settings: 7
    cells along x and y with extrapolated edges, 10 along the belief axis with frozen edges, rebuilt when the front
    may have moved), on the default window of 41 belief cells (the default for two hypotheses is 61, with a belief
    band of 15: tests/test_bafrs_default_grid.py) and on the paper's grid: their sets are within 1/100 of a cell of the
    full grid's, with fewer cell updates than the full grid and a third fewer than the uniform band of before
    (10 cells with frozen edges on every axis, also within 1/100 of a cell), and fewer band rebuilds."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    times = np.linspace(0.0, 1.5, 16)
    default = reach.BAFRSPredictor(human, delta=0.1, grid=grid, belief_cells=41)
    assert default.settings.band == (7, 7, 10)
    assert default.settings.band_edges == ("extrapolate", "extrapolate", "freeze")
    full = reach.BAFRSPredictor(human, delta=0.1, grid=grid, belief_cells=41,
                                settings=dataclasses.replace(default.settings, band=None, active_box=False))
    uniform = reach.BAFRSPredictor(human, delta=0.1, grid=grid, belief_cells=41, settings=dataclasses.replace(
        default.settings, band=reach.bafrs.UNIFORM_BAND, band_edges=reach.bafrs.UNIFORM_BAND_EDGES,
        band_rebuild=None))
    a = full.solve((0.0, 0.0), (0.5, 0.5), times)
    b = uniform.solve((0.0, 0.0), (0.5, 0.5), times)
    c = default.solve((0.0, 0.0), (0.5, 0.5), times)
    assert front_shift_cells(a.grid, times, a.values, b.values) <= 0.01
    assert front_shift_cells(a.grid, times, a.values, c.values) <= 0.01
    assert b.stats["cells_updated"] < 0.85 * a.stats["cells_updated"]
    assert c.stats["cells_updated"] < 0.7 * b.stats["cells_updated"]
    assert c.stats["band_rebuilds"] < b.stats["band_rebuilds"]


def test_bafrs_extrapolated_and_frozen_band_edges_match_the_full_grid():
    """Both band-edge treatments follow the full grid on the BA-FRS (default window, 8 cells): neither is more
    than 0.025 cells away, and the solve with frozen edges leaves every cell outside the band at its value."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    times = np.linspace(0.0, 1.5, 16)
    out = {}
    for name, kw in {"full": {"active_box": False}, "extrapolate": {"band": 8},
                     "freeze": {"band": 8, "band_edges": "freeze"}}.items():
        pred = reach.BAFRSPredictor(human, delta=0.1, settings=Settings(integrator="rk2", box_margin=8, **kw))
        out[name] = pred.solve((0.0, 0.0), (0.5, 0.5), times)
    grid = out["full"].grid
    for name in ("extrapolate", "freeze"):
        assert front_shift_cells(grid, times, out["full"].values, out[name].values) <= 0.025, name


def test_frozen_band_edges_keep_the_values_outside_the_band():
    """With band_edges="freeze", one step changes only the band's cells (and the grid's own ghost layers)."""
    grid = Grid((-5, -5), (5, 5), (101, 101))
    settings = Settings(band=5, band_edges="freeze")
    st = _Stepper(ConstantSpeedHuman(1.0), grid, settings, grid.ball((0, 0), 1.0))
    before = st.V[st.inner].copy()
    st.step(0.0, 0.05)
    inside = np.zeros(grid.size, dtype=bool)
    inside[st.band.cells] = True
    changed = (st.V[st.inner] != before).reshape(-1)
    assert changed.any()
    assert not np.any(changed & ~inside)


def test_translation_system_without_hamiltonian_cells_uses_the_bounding_box():
    """A system defined outside the package with only `hamiltonian(grid, box, t, p)` (not subclassing
    reach.System) is exact on the band too: V(t, z) = l(z - c t)."""
    class Drift:
        def dissipation(self, grid):
            return np.array([0.5, 0.25]).reshape(2, 1, 1)

        def hamiltonian(self, grid, box, t, p):
            return 0.5 * p[0] + 0.25 * p[1]

    grid = Grid((-2, -2), (2, 2), (81, 81))
    times = np.linspace(0.0, 1.0, 6)
    full = solve(Drift(), grid, grid.ball((0, 0), 0.5), times, Settings(active_box=False))
    band = solve(Drift(), grid, grid.ball((0, 0), 0.5), times, Settings(band=8))
    assert front_shift_cells(grid, times, full.values, band.values) <= 0.01
    X, Y = np.meshgrid(*grid.axes, indexing="ij")
    exact = np.hypot(X - 0.5, Y - 0.25) - 0.5  # l(z - c t) at t = 1
    near = np.abs(exact) < 0.1
    assert np.max(np.abs(band.values[-1][near] - exact[near])) < 0.1 * grid.spacing[0]


def _reference_band(V, width, periodic):
    """Cells within `width` (one number, or one per axis: a box in index space) of a pair of axis neighbours of
    different signs."""
    widths = np.broadcast_to(width, (V.ndim,))
    neg = V <= 0
    inter = np.zeros_like(neg)
    for d in range(V.ndim):
        a = np.moveaxis(neg, d, 0)
        i = np.moveaxis(inter, d, 0)
        diff = a[1:] != a[:-1]
        i[1:] |= diff
        i[:-1] |= diff
        if periodic[d]:
            w = a[0] != a[-1]
            i[0] |= w
            i[-1] |= w
    mode = ["wrap" if p else "constant" for p in periodic]
    out = inter.copy()
    for d in range(V.ndim):  # separable dilation, wrapping on periodic axes
        size = [1] * V.ndim
        size[d] = 2 * int(widths[d]) + 1
        out = ndimage.maximum_filter(out.astype(np.uint8), size=size, mode=mode[d]).astype(bool)
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 4), st.integers(4, 7), st.integers(0, 2 ** 31 - 1), st.booleans(), st.booleans())
def test_band_cells_are_the_dilated_interface(ndim, width, seed, periodic_last, per_axis):
    rng = np.random.default_rng(seed)
    shape = tuple(int(n) for n in rng.integers(5, 12, ndim))
    if per_axis:  # one half-width per axis
        width = tuple(int(w) for w in rng.integers(4, 8, ndim))
    periodic = (False,) * (ndim - 1) + (periodic_last,)
    V = rng.normal(size=shape) + 0.7  # scattered negative cells: many interfaces
    padded = np.zeros(tuple(n + 2 * GHOST for n in shape))
    padded[tuple(slice(GHOST, GHOST + n) for n in shape)] = V
    strides = np.array([s // 8 for s in padded.strides], dtype=np.int64)
    band = Band(shape, periodic, width)
    band.rebuild(padded.reshape(-1), strides, np.zeros(ndim, dtype=np.int64), np.array(shape, dtype=np.int64))
    got = np.zeros(int(np.prod(shape)), dtype=bool)
    got[band.cells] = True
    np.testing.assert_array_equal(got.reshape(shape), _reference_band(V, width, periodic))
    # the segments address the same cells in the padded array
    vals = np.concatenate([padded.reshape(-1)[b:b + n] for b, n in zip(band.seg_base, band.seg_len)]) \
        if len(band.seg_base) else np.zeros(0)
    np.testing.assert_array_equal(vals, V.reshape(-1)[band.cells])


@pytest.mark.parametrize("kw,words", [({"band": 3}, "band"), ({"band": 2.5}, "band"),
                                      ({"band": 6, "band_rebuild": 0}, "band_rebuild"),
                                      ({"band": 6, "active_box": False}, "active_box"),
                                      ({"band": 6, "band_edges": "linear"}, "band_edges"),
                                      ({"band": (6, 3)}, "band"), ({"band": ()}, "band"),
                                      ({"band": (6, 6.5)}, "band"), ({"band": (6, True)}, "band"),
                                      ({"band": 6, "band_edges": ("freeze", "linear")}, "band_edges"),
                                      ({"band": 6, "band_edges": ()}, "band_edges"),
                                      ({"band": 6, "band_rebuild": "often"}, "band_rebuild"),
                                      ({"band": 6, "band_rebuild": True}, "band_rebuild")])
def test_bad_band_settings(kw, words):
    with pytest.raises(SettingsError, match=words):
        Settings(**kw)


def test_rebuild_interval_keeps_the_front_inside_the_band():
    assert Settings(band=6, cfl=0.75).band_rebuild_steps() == 2
    assert Settings(band=4).band_rebuild_steps() == 1
    assert Settings(band=6, band_rebuild=5).band_rebuild_steps() == 5
    assert Settings().band_rebuild_steps() == 0
    assert Settings(band=(9, 6, 12)).band_rebuild_steps() == 2  # the narrowest axis


def test_per_axis_band_settings_are_checked_against_the_grid():
    """A tuple of widths or edges must have one entry per axis; one value applies to every axis."""
    s = Settings(band=[5, 6], band_edges=["extrapolate", "freeze"])
    assert s.band == (5, 6) and s.band_edges == ("extrapolate", "freeze")  # lists become tuples (hashable)
    np.testing.assert_array_equal(s.band_widths(2), [5, 6])
    np.testing.assert_array_equal(s.band_extrapolated_axes(2), [True, False])
    np.testing.assert_array_equal(Settings(band=5).band_widths(3), [5, 5, 5])
    np.testing.assert_array_equal(Settings(band=5, band_edges="freeze").band_extrapolated_axes(3), [False] * 3)
    grid = Grid((-1, -1, -1), (1, 1, 1), (11, 11, 11))
    for kw, words in (({"band": (5, 6)}, "band = \\(5, 6\\) has 2 entries for a 3-D grid"),
                      ({"band": 5, "band_edges": ("freeze", "freeze")}, "band_edges")):
        with pytest.raises(SettingsError, match=words):
            solve(ConstantSpeedHuman(1.0), grid, grid.ball((0, 0, 0), 0.5), [0.0, 0.1], Settings(**kw))


def test_front_rebuilds_follow_the_slowest_axis_and_keep_the_front_inside_the_band():
    """band_rebuild="front": a drift along x only (alpha_y = 0) moves the front by at most 0.5 dt / dx cells per
    step along x and not at all along y, so rebuilds come when the x slack (w_x - GHOST - 1 cells) is used up,
    and at every step the zero crossings are at least GHOST + 1 cells inside the band along x."""
    class DriftX:
        def dissipation(self, grid):
            return np.array([0.5, 0.0]).reshape(2, 1, 1)

        def hamiltonian(self, grid, box, t, p):
            return 0.5 * p[0]

    grid = Grid((-2, -2), (2, 2), (81, 81))
    wx, wy = 8, 5
    settings = Settings(band=(wx, wy), band_rebuild="front", cfl=0.45)
    st = _Stepper(DriftX(), grid, settings, grid.ball((0, 0), 0.5))
    t, rebuilt_at = 0.0, []
    for k in range(40):
        before = st.stats.get("band_rebuilds", 0)
        t = st.step(t, 10.0)
        if st.stats["band_rebuilds"] > before:
            rebuilt_at.append(k)
        inside = np.zeros(grid.size, dtype=bool)
        inside[st.band.cells] = True
        inside = inside.reshape(grid.shape)
        neg = st.V[st.inner] <= 0
        cross = np.zeros_like(neg)
        cross[1:] |= neg[1:] != neg[:-1]
        cross[:-1] |= neg[1:] != neg[:-1]
        ix, iy = np.nonzero(cross)
        for dx in range(-(GHOST + 1), GHOST + 2):
            assert np.all(inside[np.clip(ix + dx, 0, 80), iy]), (k, dx)
    expected = int((wx - GHOST - 1) / settings.cfl)  # the front moves dt alpha_x / dx = cfl cells per step
    assert len(rebuilt_at) >= 4 and np.all(np.diff(rebuilt_at) == expected)
    assert settings.band_rebuild_steps() < expected  # the rule without "front": the narrowest axis, y


def test_extrapolated_band_edges_follow_the_linear_rule():
    """Beyond each end of a run of band cells along an extrapolated axis, the next cells (up to GHOST, up to
    the next band cell) hold e + k copysign(min(|e - f|, BAND_SLOPE_RATIO |f - g|), e), e the end value and f, g
    the next cells in the run (|e - f| in a run of fewer than three cells); along
    a frozen axis nothing outside the band changes. Checked against a direct loop over the lines."""
    rng = np.random.default_rng(5)
    shape = (14, 17)
    V = rng.normal(size=shape) + 0.5
    padded = np.zeros(tuple(n + 2 * GHOST for n in shape))
    inner = tuple(slice(GHOST, GHOST + n) for n in shape)
    padded[inner] = V
    strides = np.array([s // 8 for s in padded.strides], dtype=np.int64)
    band = Band(shape, (False, False), (4, 4))
    lo, bshape = np.zeros(2, dtype=np.int64), np.array(shape, dtype=np.int64)
    mark = rng.random(shape) < 0.6  # an arbitrary band: runs of every length, gaps of one and more cells
    band.rebuild(padded.reshape(-1), strides, lo, bshape)
    band.mark[:] = mark.reshape(-1)
    band._edges = None
    for axes in ((True, False), (False, True), (True, True)):
        got = padded.copy()
        band.extrapolate(got.reshape(-1), strides, np.array(axes))
        want = padded.copy()
        for d in range(2):
            if not axes[d]:
                continue
            for j in range(shape[1 - d]):  # each line along axis d, in order; later writes win
                line = np.moveaxis(want, d, 0)[:, GHOST + j]
                m = mark[:, j] if d == 0 else mark[j, :]
                n = shape[d]
                for i in np.flatnonzero(m):
                    after = i + 1 < n and m[i + 1]
                    before = i > 0 and m[i - 1]
                    for direction, has_next, neighbour in ((1, after, i - 1), (-1, before, i + 1)):
                        if has_next:
                            continue
                        e = line[GHOST + i]
                        inside = before if direction == 1 else after
                        f = line[GHOST + neighbour] if inside else e
                        step = abs(e - f)
                        i2 = i - 2 * direction  # the next cell inside: the slope is at most 2 times its step
                        if inside and 0 <= i2 < n and m[i2]:
                            step = min(step, BAND_SLOPE_RATIO * abs(f - line[GHOST + i2]))
                        slope = step if e >= 0 else -step
                        for k in range(1, GHOST + 1):
                            ii = i + direction * k
                            if 0 <= ii < n and m[ii]:
                                break
                            if not -GHOST <= ii < n + GHOST:
                                break
                            line[GHOST + ii] = e + k * slope
        np.testing.assert_array_equal(got, want)
        assert np.array_equal(got[inner][mark], V[mark])  # the band itself is untouched


def test_parallel_band_kernels_give_the_serial_results(monkeypatch):
    """Bands of at least reach.solver.PARALLEL_MIN_CELLS cells use the parallel kernels: same numbers."""
    import reach.solver
    grid = Grid((-2, -2, -np.pi), (2, 2, np.pi), (31, 31, 16), periodic=(2,))
    l0 = np.maximum(grid.ball((0, 0), 0.4, dims=(0, 1)), grid.box([-0.5], [0.5], dims=(2,)))
    for mode in ("set", "tube"):
        serial = solve(DubinsCarSystem(1.0, 1.0), grid, l0, [0, 0.3, 0.6], Settings(mode=mode, band=5))
        monkeypatch.setattr(reach.solver, "PARALLEL_MIN_CELLS", 0)
        parallel = solve(DubinsCarSystem(1.0, 1.0), grid, l0, [0, 0.3, 0.6], Settings(mode=mode, band=5))
        monkeypatch.undo()
        np.testing.assert_allclose(parallel.values, serial.values, rtol=0, atol=1e-12)


def test_band_never_adds_a_zero_crossing_outside_the_band():
    """The edge extrapolation keeps every cell's sign where the band does not reach: the far field of a disk
    stays positive and its centre negative however long the solve."""
    grid = Grid((-5, -5), (5, 5), (101, 101))
    sol = solve(ConstantSpeedHuman(1.0), grid, grid.ball((0, 0), 1.0), [0.0, 0.5, 1.0, 2.0], Settings(band=4))
    X, Y = np.meshgrid(*grid.axes, indexing="ij")
    R = np.hypot(X, Y)
    for k, t in enumerate([0.0, 0.5, 1.0, 2.0]):
        assert np.all(sol.values[k][R > 1.0 + t + 0.2] > 0)
        assert np.all(sol.values[k][R < 1.0 + t - 0.2] < 0)
