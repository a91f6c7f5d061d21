"""reach.Grid: coordinates, spacing, periodic axes and the signed-distance initial values."""
import numpy as np
import pytest

import reach
from reach import Grid, GridError


def test_spacing_and_axes_non_periodic_include_both_ends():
    g = Grid(lo=(-5, 0), hi=(5, 2), shape=(101, 21))
    np.testing.assert_allclose(g.spacing, [0.1, 0.1])
    assert g.axes[0][0] == -5 and g.axes[0][-1] == pytest.approx(5)
    assert g.axes[1][-1] == pytest.approx(2)
    assert g.ndim == 2 and g.size == 101 * 21
    X, Y = g.mesh()
    assert X.shape == Y.shape == (101, 21)
    assert X[3, 7] == pytest.approx(g.axes[0][3]) and Y[3, 7] == pytest.approx(g.axes[1][7])


def test_periodic_axis_excludes_the_upper_end():
    g = Grid(lo=(0, -np.pi), hi=(1, np.pi), shape=(11, 36), periodic=(1,))
    assert g.periodic == (False, True)
    assert g.spacing[1] == pytest.approx(2 * np.pi / 36)
    assert g.axes[1][-1] == pytest.approx(np.pi - 2 * np.pi / 36)
    # the three ways of naming periodic axes agree
    assert Grid((0, 0), (1, 1), (5, 5), periodic=[False, True]).periodic == (False, True)
    assert Grid((0, 0), (1, 1), (5, 5), periodic=True).periodic == (True, True)


def test_ball_is_the_signed_distance_to_a_disk():
    g = Grid((-2, -2), (2, 2), (41, 41))
    phi = g.ball(center=(0.5, -0.3), radius=0.7)
    X, Y = g.mesh()
    np.testing.assert_allclose(phi, np.hypot(X - 0.5, Y + 0.3) - 0.7, atol=1e-12)
    assert phi.shape == g.shape and phi.flags.writeable


def test_ball_over_some_dims_is_a_cylinder_and_wraps_on_periodic_axes():
    g = Grid((-1, -1, -np.pi), (1, 1, np.pi), (11, 11, 24), periodic=(2,))
    cyl = g.ball((0.2, 0.1), 0.3, dims=(0, 1))
    assert np.all(cyl == cyl[:, :, :1])  # constant along the third axis
    # a "ball" in heading around pi wraps to -pi
    hb = g.ball((np.pi,), 0.5, dims=(2,))
    th = g.axes[2]
    expected = np.abs((th - np.pi + np.pi) % (2 * np.pi) - np.pi) - 0.5
    np.testing.assert_allclose(hb[0, 0], expected, atol=1e-12)
    assert hb[0, 0, 0] < 0  # -pi is inside a ball around +pi


def test_box_is_the_exact_signed_distance():
    g = Grid((-3, -3), (3, 3), (61, 61))
    phi = g.box(lo=(-1, -0.5), hi=(1, 0.5))
    X, Y = g.mesh()
    # independent: distance to the rectangle outside, minus distance to its boundary inside
    dx = np.maximum(np.abs(X) - 1, 0)
    dy = np.maximum(np.abs(Y) - 0.5, 0)
    outside = np.hypot(dx, dy)
    inside = np.minimum(1 - np.abs(X), 0.5 - np.abs(Y))
    inside_mask = (np.abs(X) <= 1) & (np.abs(Y) <= 0.5)
    expected = np.where(inside_mask, -inside, outside)
    np.testing.assert_allclose(phi, expected, atol=1e-12)


def test_index_of_and_contains_point():
    g = Grid((-1, 0), (1, 2 * np.pi), (21, 16), periodic=(1,))
    assert g.index_of((0.0, 0.0)) == (10, 0)
    assert g.index_of((1.0, 2 * np.pi - 1e-9)) == (20, 0)  # periodic wrap
    with pytest.raises(GridError, match="outside the grid"):
        g.index_of((1.5, 0))
    with pytest.raises(GridError, match="coordinates"):
        g.index_of((0.0,))
    assert g.contains_point((0.5, 100.0)) and not g.contains_point((1.5, 0.0))


def test_sub_and_shifted():
    g = Grid((-1, -2, 0), (1, 2, 1), (11, 21, 6), periodic=(2,))
    s = g.sub((0, 2))
    assert s.shape == (11, 6) and s.periodic == (False, True)
    t = g.shifted((1.0, -1.0, 0.5))
    np.testing.assert_allclose(t.axes[0], g.axes[0] + 1.0)
    np.testing.assert_allclose(t.spacing, g.spacing)


@pytest.mark.parametrize("kwargs, words", [
    (dict(lo=(0, 0), hi=(1,), shape=(5, 5)), "same length"),
    (dict(lo=(0, 1), hi=(1, 1), shape=(5, 5)), "lo < hi"),
    (dict(lo=(0, 0), hi=(1, 1), shape=(5, 4)), "at least 5 points"),
    (dict(lo=(0, 0), hi=(1, 1), shape=(5, 5), periodic=(3,)), "out of range"),
    (dict(lo=(0, np.nan), hi=(1, 1), shape=(5, 5)), "finite"),
])
def test_bad_grids_raise_grid_errors_naming_the_problem(kwargs, words):
    with pytest.raises(GridError, match=words):
        Grid(**kwargs)


def test_bad_balls_and_boxes():
    g = Grid((-1, -1), (1, 1), (11, 11))
    with pytest.raises(GridError, match="radius"):
        g.ball((0, 0), -1.0)
    with pytest.raises(GridError, match="not finite"):
        g.ball((np.nan, 0), 0.5)
    with pytest.raises(GridError, match="out of range"):
        g.ball((0, 0), 0.5, dims=(0, 2))
    with pytest.raises(GridError, match="lo < hi"):
        g.box((0, 0), (0, 1))
    assert issubclass(GridError, reach.ReachError) and issubclass(reach.ReachError, ValueError)
