"""Polygons standing for disks and round buffers contain the exact set (a predicted set, an obstacle or the robot
is never silently smaller than the truth): `Occupancy.from_disks`, `Occupancy.buffer`, `reach.circumscribed.grown`,
the robot footprint and a scenario's circle obstacle. The truth is analytic: points at exactly the radius (or
at exactly the buffer distance from a polygon, by shapely's exact point-polygon distance) must be covered."""
import math

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scenario_text import MINIMAL
from shapely.geometry import Point, Polygon

from reach import Occupancy
from reach.circumscribed import circumscribed_disk, circumscription_factor, grown
from safeplan import DubinsCar, load_scenario


def circle_points(center, radius, n=4096):
    """n points at exactly `radius` (m) from `center`, including the angles of the polygons' tangent points."""
    a = np.concatenate([np.linspace(0, 2 * math.pi, n, endpoint=False),
                        (np.arange(128) + 0.5) * math.pi / 64, np.arange(128) * math.pi / 64])
    return shapely.points(np.column_stack([center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)]))


def test_a_plain_shapely_disk_is_smaller_than_the_circle():
    """Why the helpers exist: shapely's vertices lie on the circle, its chords inside it."""
    poly = Point(0.0, 0.0).buffer(1.0, quad_segs=32)
    assert not np.all(shapely.covers(poly, circle_points((0.0, 0.0), 1.0)))


@settings(max_examples=60, deadline=None)
@given(cx=st.floats(-50, 50), cy=st.floats(-50, 50), r=st.floats(1e-3, 20.0))
def test_from_disks_contains_every_disk(cx, cy, r):
    occ = Occupancy.from_disks([0.0, 1.0], [(cx, cy), (cx + r, cy)], [r, 0.5 * r])
    for poly, c, rad in zip(occ.sets, [(cx, cy), (cx + r, cy)], [r, 0.5 * r]):
        assert np.all(shapely.covers(poly, circle_points(c, rad))), (c, rad)
        # and barely larger: its vertices lie within the circumscription factor of the radius
        far = np.max(np.hypot(*(shapely.get_coordinates(poly) - np.asarray(c)).T))
        assert far <= rad * circumscription_factor() * (1 + 1e-12) + 1e-12
        assert poly.area <= math.pi * rad ** 2 * 1.001


@settings(max_examples=40, deadline=None)
@given(r=st.floats(0.01, 5.0), segs=st.sampled_from([4, 8, 16, 32]))
def test_circumscribed_disk_contains_the_disk_for_any_segment_count(r, segs):
    poly = circumscribed_disk((1.0, -2.0), r, quad_segs=segs)
    assert np.all(shapely.covers(poly, circle_points((1.0, -2.0), r)))


def exact_buffer_boundary(poly: Polygon, d: float, n_per_vertex: int = 720) -> np.ndarray:
    """Points at exactly distance d (m) from poly: around each vertex and off each edge, kept where shapely's
    exact point-polygon distance is d (within 1e-9 relative)."""
    verts = shapely.get_coordinates(poly.exterior)[:-1]
    a = np.linspace(0, 2 * math.pi, n_per_vertex, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a)])
    pts = (verts[:, None, :] + d * ring[None]).reshape(-1, 2)
    for p, q in zip(verts, np.roll(verts, -1, axis=0)):
        normal = np.array([q[1] - p[1], p[0] - q[0]]) / math.hypot(*(q - p))
        s = np.linspace(0, 1, 50)[:, None]
        pts = np.vstack([pts, p + s * (q - p) + d * normal, p + s * (q - p) - d * normal])
    dist = shapely.distance(poly, shapely.points(pts))
    return pts[np.abs(dist - d) <= 1e-9 * max(d, 1.0)]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), d=st.floats(0.01, 2.0), segs=st.sampled_from([8, 16]))
def test_grown_contains_the_exact_grown_set(seed, d, segs):
    rng = np.random.default_rng(seed)
    poly = shapely.convex_hull(shapely.multipoints(rng.uniform(-1, 1, (6, 2))))
    if not isinstance(poly, Polygon) or poly.area < 1e-3:
        return
    boundary = exact_buffer_boundary(poly, d)
    assert len(boundary) > 100
    assert np.all(shapely.covers(grown(poly, d, quad_segs=segs), shapely.points(boundary)))
    # the plain buffer misses some of them: the test can fail
    assert not np.all(shapely.covers(poly.buffer(d, quad_segs=segs), shapely.points(boundary)))


def test_occupancy_buffer_contains_the_grown_sets():
    square = shapely.box(0, 0, 1, 1)
    occ = Occupancy([0.0, 1.0], [square, Polygon()]).buffer(0.3)
    assert occ.sets[1].is_empty
    assert np.all(shapely.covers(occ.sets[0], shapely.points(exact_buffer_boundary(square, 0.3))))


def test_the_robot_footprint_contains_the_robot_disk():
    disk = DubinsCar(radius=0.25).footprint(1.0, 2.0)
    assert np.all(shapely.covers(disk, circle_points((1.0, 2.0), 0.25)))


def test_a_circle_obstacle_contains_the_circle(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(MINIMAL.replace("bounds = [-3, -3, 3, 3]", "bounds = [-3, -3, 3, 3]\n[[world.obstacles]]\n"
                                                           "circle = [0.0, 2.0, 0.5]"))
    geom = load_scenario(p).world.obstacles[0].geometry
    assert np.all(shapely.covers(geom, circle_points((0.0, 2.0), 0.5)))


def test_from_disks_names_a_shape_mismatch():
    import pytest

    from reach.errors import OccupancyError
    with pytest.raises(OccupancyError, match="centers must be 3"):
        Occupancy.from_disks([0.0, 1.0, 2.0], [(0.0, 0.0), (1.0, 0.0)], 0.3)
    with pytest.raises(OccupancyError, match="radii must be one number or 3"):
        Occupancy.from_disks([0.0, 1.0, 2.0], [(0.0, 0.0)] * 3, [0.3, 0.3])
    with pytest.raises(OccupancyError, match="non-negative"):
        Occupancy.from_disks([0.0, 1.0], [(0.0, 0.0)] * 2, -0.1)
