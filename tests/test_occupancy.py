"""reach.Occupancy and contour_set: polygons from level sets, projection, time queries, serialisation."""
import json

import numpy as np
import pytest
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon

import reach
from reach import Grid, GridError, Occupancy, OccupancyError, contour_set


def _field(grid, f):
    X, Y = grid.mesh()
    return f(X, Y)


def test_contour_of_a_disk_field_is_the_disk():
    g = Grid((-2, -2), (2, 2), (81, 81))
    z = g.ball((0.3, -0.2), 1.0)
    poly = contour_set(g.axes[0], g.axes[1], z)
    assert isinstance(poly, Polygon) and poly.is_valid
    exact = Point(0.3, -0.2).buffer(1.0, quad_segs=128)
    # linear interpolation on the cell edges: chords inside the circle, error O(dx^2)
    assert poly.symmetric_difference(exact).area < 0.01 * exact.area
    xy = shapely.get_coordinates(poly)
    r = np.hypot(xy[:, 0] - 0.3, xy[:, 1] + 0.2)
    assert np.all(r <= 1.0 + 1e-9) and np.all(r >= 1.0 - 1e-3)  # vertices on the circle (to interpolation)


def test_contour_keeps_holes_and_parts():
    g = Grid((-3, -3), (3, 3), (121, 121))
    ring = np.abs(g.ball((0, 0), 1.5)) - 0.4  # annulus 1.1 <= r <= 1.9
    poly = contour_set(g.axes[0], g.axes[1], ring)
    assert isinstance(poly, Polygon) and len(poly.interiors) == 1
    assert poly.area == pytest.approx(np.pi * (1.9 ** 2 - 1.1 ** 2), rel=0.01)
    assert not poly.contains(Point(0, 0)) and poly.contains(Point(1.5, 0))
    two = np.minimum(g.ball((-1.5, 0), 0.5), g.ball((1.5, 0), 0.5))
    multi = contour_set(g.axes[0], g.axes[1], two)
    assert isinstance(multi, MultiPolygon) and len(multi.geoms) == 2


def test_contour_of_nothing_and_of_a_single_cell():
    g = Grid((-1, -1), (1, 1), (21, 21))
    assert contour_set(g.axes[0], g.axes[1], np.ones(g.shape)).is_empty
    z = np.ones(g.shape)
    z[10, 10] = -1.0
    tiny = contour_set(g.axes[0], g.axes[1], z)
    assert not tiny.is_empty and tiny.contains(Point(0, 0))


def test_from_values_projects_by_a_minimum_over_the_other_axes():
    # 3-D values whose set shrinks along the third axis: the projection is the largest slice
    g = Grid((-2, -2, 0), (2, 2, 1), (41, 41, 5))
    r = 0.5 + g.axes[2]  # radius 0.5 .. 1.5 along axis 2
    V = g.ball((0, 0), 1.0, dims=(0, 1)) + 1.0 - r[None, None, :]
    occ = Occupancy.from_values(g, [0.0], V[None])
    assert occ.sets[0].area == pytest.approx(np.pi * 1.5 ** 2, rel=0.01)
    # swapped dims give the mirrored geometry
    g2 = Grid((-2, -1), (2, 1), (41, 21))
    W = g2.ball((1.0, 0.5), 0.4)[None]
    a = Occupancy.from_values(g2, [0.0], W, dims=(0, 1)).sets[0]
    b = Occupancy.from_values(g2, [0.0], W, dims=(1, 0)).sets[0]
    assert a.centroid.x == pytest.approx(1.0, abs=1e-6) and b.centroid.x == pytest.approx(0.5, abs=1e-6)
    assert a.area == pytest.approx(b.area)


def test_margin_buffers_outward():
    g = Grid((-2, -2), (2, 2), (41, 41))
    V = g.ball((0, 0), 1.0)[None]
    raw = Occupancy.from_values(g, [0.0], V).sets[0]
    grown = Occupancy.from_values(g, [0.0], V, margin=0.2).sets[0]
    assert grown.contains(raw)
    assert grown.hausdorff_distance(raw) == pytest.approx(0.2, abs=0.02)


def test_simplify_still_contains_the_unsimplified_set():
    g = Grid((-2, -2), (2, 2), (81, 81))
    V = g.ball((0, 0), 1.0)[None]
    raw = Occupancy.from_values(g, [0.0], V).sets[0]
    simple = Occupancy.from_values(g, [0.0], V, simplify=0.05).sets[0]
    assert simple.buffer(1e-9).contains(raw)
    assert len(simple.exterior.coords) < len(raw.exterior.coords)


def test_at_between_times_is_the_union_of_the_neighbours():
    occ = Occupancy.from_disks([0.0, 1.0, 2.0], [(0, 0), (1, 0), (2, 0)], [0.3, 0.3, 0.3])
    assert occ.at(1.0).equals(occ.sets[1])
    mid = occ.at(0.5)
    assert mid.contains(occ.sets[0].buffer(-1e-6)) and mid.contains(occ.sets[1].buffer(-1e-6))
    assert occ.contains([(0.0, 0.0), (1.0, 0.0), (0.5, 0.5)], 0.5).tolist() == [True, True, False]
    np.testing.assert_allclose(occ.distance([(0.0, 1.3)], 0.0), [1.0], atol=1e-3)
    with pytest.raises(OccupancyError, match="outside"):
        occ.at(2.5)
    assert occ.covers(2.0) and not occ.covers(-0.1)


def test_empty_sets_are_handled():
    occ = Occupancy([0.0, 1.0], [Polygon(), Point(0, 0).buffer(1)])
    assert occ.contains([(0, 0)], 0.0).tolist() == [False]
    assert occ.distance([(0, 0)], 0.0)[0] == np.inf
    assert occ.areas()[0] == 0.0


def test_serialisation_round_trip_and_operations():
    occ = Occupancy.from_disks([0.0, 0.5], [(0, 0), (1, 1)], [0.2, 0.4])
    back = Occupancy.from_dict(json.loads(json.dumps(occ.to_dict())))
    np.testing.assert_allclose(back.times, occ.times)
    for a, b in zip(back.sets, occ.sets):
        assert a.symmetric_difference(b).area < 1e-9
    assert occ.buffer(0.1).areas()[0] == pytest.approx(np.pi * 0.3 ** 2, rel=0.01)
    assert occ.shifted_time(2.0).t_start == 2.0
    u = occ.union(Occupancy.from_disks([0.0, 0.5], [(3, 0), (3, 0)], [0.1, 0.1]))
    assert isinstance(u.sets[0], MultiPolygon)
    assert occ.bounds()[2] == pytest.approx(1.4, abs=1e-3)


@pytest.mark.parametrize("times, sets, words", [
    ([0.0, 1.0], [Polygon()], "2 times but 1 sets"),
    ([1.0, 0.5], [Polygon(), Polygon()], "strictly increasing"),
    ([0.0, np.nan], [Polygon(), Polygon()], "finite"),
    ([0.0], ["not a geometry"], "not a shapely geometry"),
    ([], [], "at least one time"),
])
def test_bad_occupancies(times, sets, words):
    with pytest.raises(OccupancyError, match=words):
        Occupancy(times, sets)


def test_from_values_checks_shapes_and_dims():
    g = Grid((-1, -1), (1, 1), (11, 11))
    with pytest.raises(OccupancyError, match="do not match"):
        Occupancy.from_values(g, [0.0, 1.0], np.zeros((1, 11, 11)))
    with pytest.raises(OccupancyError, match="two distinct axes"):
        Occupancy.from_values(g, [0.0], np.zeros((1, 11, 11)), dims=(0, 0))
    assert issubclass(OccupancyError, reach.ReachError)


def test_invalid_input_geometry_is_repaired():
    bowtie = Polygon([(0, 0), (1, 1), (1, 0), (0, 1)])
    occ = Occupancy([0.0], [bowtie])
    assert occ.sets[0].is_valid and shapely.area(occ.sets[0]) > 0


def test_dict_round_trip_is_bit_exact_and_keeps_truncation():
    # coordinates with all 53 bits used: text formats round them, WKB must not
    rng = np.random.default_rng(7)
    ring = [(float(x), float(y)) for x, y in rng.uniform(-1, 1, (5, 2)) * np.pi]
    hole_poly = Polygon([(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)], [[(0.1, 0.1), (0.3, 0.1), (0.2, 1/3)]])
    sets = [Polygon(ring).convex_hull, Polygon(), hole_poly,
            MultiPolygon([Point(0, 0).buffer(1 / 7), Point(3, 0).buffer(np.e / 10)])]
    occ = Occupancy([0.0, 0.1, 0.2, 0.30000000000000004], sets, truncated_from=0.2)
    back = Occupancy.from_dict(json.loads(json.dumps(occ.to_dict())))
    assert back.times.tolist() == occ.times.tolist()
    assert back.truncated_from == 0.2
    for a, b in zip(back.sets, occ.sets):
        assert a.geom_type == b.geom_type and a.equals_exact(b, 0.0)
        assert np.array_equal(shapely.get_coordinates(a), shapely.get_coordinates(b))


def test_dict_of_the_older_wkt_layout_still_loads():
    occ = Occupancy.from_disks([0.0, 0.5], [(0, 0), (1, 1)], [0.2, 0.4])
    old = {"times": [0.0, 0.5], "wkt": [g.wkt for g in occ.sets]}          # as written before WKB, no truncation
    back = Occupancy.from_dict(json.loads(json.dumps(old)))
    assert back.truncated_from is None
    for a, b in zip(back.sets, occ.sets):
        assert a.symmetric_difference(b).area < 1e-9


@pytest.mark.parametrize("d, words", [
    ({"times": [0.0]}, "needs 'times' and 'wkb'"),
    ([1, 2], "needs 'times' and 'wkb'"),
    ({"times": [0.0], "wkb": "00"}, "must be a list of strings"),
    ({"times": [0.0], "wkb": ["zz-not-hex"]}, r"'wkb'\[0\] is not a valid WKB geometry"),
    ({"times": [0.0], "wkt": ["POLYGON ((0 0, 1"]}, r"'wkt'\[0\] is not a valid WKT geometry"),
])
def test_bad_occupancy_dicts(d, words):
    with pytest.raises(OccupancyError, match=words):
        Occupancy.from_dict(d)


def test_contour_set_refuses_nan_and_a_wrong_shape_with_our_error():
    x = np.linspace(-1.0, 1.0, 21)
    X, Y = np.meshgrid(x, x, indexing="ij")
    z = np.hypot(X, Y) - 0.5
    assert abs(contour_set(x, x, z).area - np.pi * 0.25) < 0.02   # the valid field still works
    z[3, 7] = np.nan
    with pytest.raises(GridError, match=r"1 NaN value\(s\), the first at index \(3, 7\)"):
        contour_set(x, x, z)
    with pytest.raises(GridError, match=r"shape \(21, 20\), expected .* \(21, 21\)"):
        contour_set(x, x, np.zeros((21, 20)))
    assert issubclass(GridError, ValueError)
