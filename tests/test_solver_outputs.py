"""`solve(..., outputs="projection")` and the projection-only `Solution`.

The truths: numpy's own minimum over the other axes of the full solve's values (computed here, not by the
package's reductions), the full-output path of the same predictor (the same polygons, coordinate for
coordinate), and the definition of the edge check (a node of the projection is in the set exactly when one of
the nodes it projects is).
"""
import dataclasses

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import reach
from reach import DubinsCarSystem, Grid, ReachError, Settings, SettingsError, solve
from reach.goal_directed_human import GoalDirectedHuman
from reach.grid_edges import edge_contact
from reach.schemes import GHOST, box_min_finite

TIMES = np.linspace(0.0, 1.0, 6)


class Translation(reach.System):
    """z' = c on any grid: H(p) = c . p (a test system, as in tests/test_solver.py)."""

    ndim_min = 1

    def __init__(self, velocity):
        self.c = np.asarray(velocity, dtype=float)

    def dissipation(self, grid):
        return np.abs(self.c).reshape((grid.ndim,) + (1,) * grid.ndim)

    def hamiltonian(self, grid, box, t, p):
        return np.tensordot(self.c, p, axes=1)


def dubins_case():
    grid = Grid(lo=(-2.0, -2.0, -np.pi), hi=(2.0, 2.0, np.pi), shape=(41, 41, 24), periodic=(False, False, True))
    l0 = np.maximum(grid.ball((0.0, 0.0), 0.4, dims=(0, 1)), np.abs(grid.axes[2])[None, None, :] - 1.0)
    return DubinsCarSystem(1.0, 1.0), grid, l0


def assert_same_sets(a, b):
    assert len(a.sets) == len(b.sets)
    for g, h in zip(a.sets, b.sets):
        assert shapely.to_wkb(g) == shapely.to_wkb(h)  # the same polygons, vertex for vertex


# -- the projection is the minimum of the full values --------------------------------------------------------
@pytest.mark.parametrize("mode", ["set", "tube"])
def test_dubins_projection_is_the_minimum_over_the_heading(mode):
    system, grid, l0 = dubins_case()
    s = Settings(integrator="rk2", mode=mode)
    full = solve(system, grid, l0, TIMES, s)
    proj = solve(system, grid, l0, TIMES, s, outputs="projection")
    assert full.outputs == "full" and proj.outputs == "projection"
    assert proj.projection().shape == (len(TIMES), 41, 41)
    assert np.array_equal(proj.projection(), np.min(full.values, axis=3))
    assert np.array_equal(proj.projection(), full.projection())
    assert proj.stats["steps"] == full.stats["steps"]
    assert_same_sets(proj.occupancy(), full.occupancy())
    assert_same_sets(proj.occupancy(margin=0.0), full.occupancy(margin=0.0))


def test_projection_onto_other_axes():
    """Axes other than (0, 1) (the minimum over a leading axis) and the axes given in either order."""
    system, grid, l0 = dubins_case()
    full = solve(system, grid, l0, TIMES)
    for dims in ((0, 2), (2, 0)):
        proj = solve(system, grid, l0, TIMES, outputs="projection", project_onto=dims)
        assert proj.project_onto == (0, 2)
        assert np.array_equal(proj.projection(dims), np.min(full.values, axis=2))
        assert_same_sets(proj.occupancy(dims=dims), full.occupancy(dims=dims))
    # a projection onto other axes than the kept ones comes from the full values (solved again)
    proj = solve(system, grid, l0, TIMES, outputs="projection")
    assert np.array_equal(proj.projection((1, 2)), np.min(full.values, axis=1))


def test_four_axes_minimum_over_two_trailing_axes():
    grid = Grid(lo=(-1.0,) * 4, hi=(1.0,) * 4, shape=(15, 13, 9, 11))
    system = Translation((0.3, -0.2, 0.25, 0.4))
    l0 = grid.ball((0.0, 0.1, -0.2, 0.0), 0.5)
    full = solve(system, grid, l0, TIMES)
    proj = solve(system, grid, l0, TIMES, outputs="projection")
    assert np.array_equal(proj.projection(), np.min(full.values, axis=(3, 4)))
    assert (proj.projection()[-1] <= 0).any() and (proj.projection()[-1] > 0).any()  # a set with a boundary


def test_two_axes_projection_is_the_values():
    grid = Grid(lo=(-1.0, -1.0), hi=(1.0, 1.0), shape=(31, 33))
    system = Translation((0.3, -0.2))
    l0 = grid.ball((0.0, 0.0), 0.3)
    full = solve(system, grid, l0, TIMES)
    proj = solve(system, grid, l0, TIMES, outputs="projection")
    assert np.array_equal(proj.projection(), full.values)
    assert_same_sets(proj.occupancy(), full.occupancy())


# -- the full values of a projection-only solution ---------------------------------------------------------
def test_values_are_solved_again_on_first_use():
    system, grid, l0 = dubins_case()
    start = l0.copy()
    proj = solve(system, grid, l0, TIMES, outputs="projection")
    l0[:] = 5.0  # the caller's array changes afterwards: the solution solves from what it was given
    full = solve(system, grid, start, TIMES)
    assert np.array_equal(proj.values, full.values)
    assert proj.outputs == "full"  # kept from then on
    assert np.array_equal(proj.at(TIMES[2]), full.values[2])


def test_projection_only_solution_without_a_way_to_solve_again():
    system, grid, l0 = dubins_case()
    made = solve(system, grid, l0, TIMES[:2], outputs="projection")
    bare = reach.Solution(grid, made.times, projection=made.projection(), settings=made.settings)
    with pytest.raises(ReachError, match="kept only its projection onto axes \\(0, 1\\).*outputs='full'"):
        _ = bare.values
    assert bare.occupancy(margin=0.0).sets[0].equals(made.occupancy(margin=0.0).sets[0])
    with pytest.raises(ReachError, match="has shape \\(2, 41, 41\\), got \\(2, 41, 24\\)"):
        reach.Solution(grid, made.times, projection=np.zeros((2, 41, 24)))
    with pytest.raises(ReachError, match="needs its values or their projection"):
        reach.Solution(grid, made.times)


def test_bad_outputs_and_axes():
    system, grid, l0 = dubins_case()
    with pytest.raises(SettingsError, match="outputs must be one of full, projection, got 'proj'"):
        solve(system, grid, l0, TIMES, outputs="proj")
    for dims in ((0, 0), (0, 3), (1,), "xy"):
        with pytest.raises(SettingsError, match="project_onto must be"):
            solve(system, grid, l0, TIMES, outputs="projection", project_onto=dims)
    with pytest.raises(SettingsError, match="two distinct axes of a 3-D grid, got \\(1, 1\\)"):
        solve(system, grid, l0, TIMES).projection((1, 1))


def test_non_finite_values_are_caught_in_projection_mode():
    _, grid, l0 = dubins_case()

    class NaNCar(DubinsCarSystem):
        def hamiltonian(self, grid, box, t, p):
            return np.full(p.shape[1:], np.nan)
    with pytest.raises(ReachError, match="became NaN or infinite.*NaNCar"):
        solve(NaNCar(1.0, 1.0), grid, l0, TIMES, outputs="projection")


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_box_min_finite_flags_any_non_finite_value(bad):
    """+inf never shows in a minimum, so the kernel's check must see it separately."""
    shape = (5, 4, 6)
    V = np.random.default_rng(1).normal(size=tuple(n + 2 * GHOST for n in shape))
    strides = np.array([s // V.itemsize for s in V.strides], dtype=np.int64)
    lo, bshape = np.zeros(3, dtype=np.int64), np.array(shape, dtype=np.int64)
    out = np.empty(20)
    assert box_min_finite(V.reshape(-1), strides, lo, bshape, 2, out)
    inner = V[GHOST:-GHOST, GHOST:-GHOST, GHOST:-GHOST]
    assert np.array_equal(out, inner.min(axis=2).reshape(-1))
    V[GHOST + 3, GHOST + 2, GHOST + 5] = bad
    assert not box_min_finite(V.reshape(-1), strides, lo, bshape, 2, out)
    V[GHOST + 3, GHOST + 2, GHOST + 5] = 0.0
    V[0, 0, 0] = bad  # a ghost cell is not on the grid
    assert box_min_finite(V.reshape(-1), strides, lo, bshape, 2, out)


# -- the edge check on a projection ------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(values=arrays(np.float64, (3, 7, 8, 5), elements=st.floats(-1.0, 1.0)), level=st.floats(-0.9, 0.9),
       cells=st.integers(0, 4), periodic_x=st.booleans())
def test_edge_contact_on_the_projection_matches_the_values(values, level, cells, periodic_x):
    grid = Grid(lo=(0.0, 0.0, 0.0), hi=(1.0, 1.0, 1.0), shape=(7, 8, 5), periodic=(periodic_x, False, False))
    projection = values.min(axis=3)
    expected = edge_contact(grid, values, (0, 1), level, cells)
    assert np.array_equal(edge_contact(grid, projection, (0, 1), level, cells), expected)
    assert np.array_equal(edge_contact(grid, projection, (1, 0), level, cells), expected)
    # the definition, written out: a node within `cells` of a non-periodic end of x or y with V <= level
    near = np.zeros((7, 8), dtype=bool)
    if not periodic_x:
        near[:cells + 1] = near[-cells - 1:] = True
    near[:, :cells + 1] = near[:, -cells - 1:] = True
    assert np.array_equal(expected, ((values <= level).any(axis=3) & near).reshape(3, -1).any(axis=1))


# -- the BA-FRS predictor: the projection path gives the full path's polygons ------------------------------
class FullOutputPredictor(reach.BAFRSPredictor):
    """The predictor as before: its solve keeps the full values whatever `predict` asks for."""

    def solve(self, position, belief, times, outputs="full"):
        return super().solve(position, belief, times, outputs="full")


def paper_like(cls, **kw):
    human = GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = Grid(lo=(-3.0, -3.0, 0.0), hi=(3.0, 3.0, 1.0), shape=(41, 41, 21))
    return cls(human, delta=0.1, grid=grid, r0=0.15, **kw)


@pytest.mark.parametrize("kw", [{}, {"belief_estimate": "least"}, {"margin": 0.0, "clip": False}])
def test_predict_projection_path_gives_the_full_paths_polygons(kw):
    times = np.linspace(0.0, 1.2, 7)
    pred, ref = paper_like(reach.BAFRSPredictor, **kw), paper_like(FullOutputPredictor, **kw)
    for position, belief in (((0.0, 0.0), (0.5, 0.5)), ((0.3, -0.2), (0.8, 0.2))):
        got = pred.predict(position, belief, times)
        want = ref.predict(position, belief, times)
        assert pred.last_solution.outputs == "projection" and ref.last_solution.outputs == "full"
        assert got.truncated_from == want.truncated_from
        assert_same_sets(got, want)
        assert np.array_equal(pred.last_belief_margins, ref.last_belief_margins)
    # the full values of the last prediction, solved again, are the full path's
    assert np.array_equal(pred.last_solution.values, ref.last_solution.values)


def test_predict_on_the_window_marks_the_same_truncation():
    """A window too small for the horizon: both paths find the same first edge time."""
    human = GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    grid = Grid(lo=(-0.6, -0.6, 0.0), hi=(0.6, 0.6, 1.0), shape=(13, 13, 11))
    times = np.linspace(0.0, 1.0, 6)
    got = reach.BAFRSPredictor(human, delta=0.1, grid=grid, on_edge="mark", settings=Settings(integrator="rk2")
                               ).predict((0.0, 0.0), (0.5, 0.5), times)
    ref = FullOutputPredictor(human, delta=0.1, grid=grid, on_edge="mark", settings=Settings(integrator="rk2"))
    want = ref.predict((0.0, 0.0), (0.5, 0.5), times)
    assert want.truncated_from is not None and got.truncated_from == want.truncated_from
    assert_same_sets(got, want)


def test_bafrs_solve_default_keeps_the_values():
    pred = paper_like(reach.BAFRSPredictor)
    sol = pred.solve((0.0, 0.0), (0.5, 0.5), TIMES)
    assert sol.outputs == "full" and sol.values.shape == (len(TIMES), 41, 41, 21)
    proj = pred.solve((0.0, 0.0), (0.5, 0.5), TIMES, outputs="projection")
    assert np.array_equal(proj.projection(), sol.values.min(axis=3))
    assert dataclasses.is_dataclass(proj.settings)


def test_full_outputs_on_a_one_axis_grid_ignore_the_projection_axes():
    grid = Grid(lo=(-1.0,), hi=(1.0,), shape=(41,))
    sol = solve(Translation((0.5,)), grid, np.abs(grid.axes[0]) - 0.2, TIMES)
    assert sol.outputs == "full" and sol.values.shape == (len(TIMES), 41)
    with pytest.raises(SettingsError, match="two distinct axes of a 1-D grid"):
        solve(Translation((0.5,)), grid, np.abs(grid.axes[0]) - 0.2, TIMES, outputs="projection")


def test_projection_only_solution_pickles_and_solves_again_after():
    import pickle

    system, grid, l0 = dubins_case()
    proj = solve(system, grid, l0, TIMES[:3], outputs="projection")
    back = pickle.loads(pickle.dumps(proj))
    assert back.outputs == "projection" and np.array_equal(back.projection(), proj.projection())
    assert np.array_equal(back.values, solve(system, grid, l0, TIMES[:3]).values)
