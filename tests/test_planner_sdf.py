"""Distance grids (safeplan.planners.sdf): rasterisation, distance transform, accuracy of the lookups the
planners steer by, and the NLP's rows agreeing with the numpy evaluation of the same spline."""
import math

import numpy as np
import pytest
import shapely
from scipy.ndimage import distance_transform_edt
from shapely.affinity import rotate
from shapely.geometry import MultiPolygon, Point, Polygon, box

from safeplan.planners import sdf


def signed_distance(geom, pts):
    """Exact signed distance (m) from points (M, 2) to a polygonal set: negative inside (shapely)."""
    p = shapely.points(pts)
    d = shapely.distance(geom, p)
    inside = shapely.contains_xy(geom, pts[:, 0], pts[:, 1])
    return np.where(inside, -shapely.distance(geom.boundary, p), d)


SHAPES = {
    "disk": Point(0.2, -0.1).buffer(0.8, quad_segs=32),
    "rotated box": rotate(box(-0.9, -0.3, 0.9, 0.3), 27, origin=(0, 0)),
    "u shape": Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, 0.6), (0.6, 0.6), (0.6, -0.6), (-1, -0.6)]),
    "two parts": MultiPolygon([Point(-0.7, 0).buffer(0.4), Point(0.7, 0.2).buffer(0.3)]),
    "ring": Point(0, 0).buffer(1.0).difference(Point(0.1, 0).buffer(0.5)),
}


def node_grid(origin, h, size):
    ax = origin[0] + h * np.arange(size)
    ay = origin[1] + h * np.arange(size)
    return np.meshgrid(ax, ay, indexing="ij")


@pytest.mark.parametrize("name", list(SHAPES))
def test_rasterisation_is_exact_at_the_nodes(name):
    geom = SHAPES[name]
    origin, h, size = np.array([-1.7, -1.6]), 0.071, 49
    edges, _ = sdf.geometry_edges(geom)
    mask = sdf.rasterize([(edges, np.zeros((0, 2)))], origin[None], [h], size)[0]
    gx, gy = node_grid(origin, h, size)
    truth = shapely.contains_xy(geom, gx, gy)
    on_boundary = shapely.distance(geom.boundary, shapely.points(np.column_stack([gx.ravel(), gy.ravel()])))
    differ = (mask != truth).ravel()
    assert np.all(on_boundary[differ] < 1e-9)
    assert truth.sum() > 20


def test_sets_smaller_than_a_cell_still_appear():
    tiny = box(0.51, 0.51, 0.53, 0.53)
    edges, verts = sdf.geometry_edges(tiny)
    mask = sdf.rasterize([(edges, verts)], np.array([[0.0, 0.0]]), [0.1], 11)[0]
    assert mask.sum() >= 1 and mask[5, 5]


def test_feature_transform_finds_the_nearest_seed():
    rng = np.random.default_rng(1)
    seed = rng.random((37, 37)) < 0.02
    fi = np.zeros((37, 37), dtype=np.int64)
    fj = np.zeros((37, 37), dtype=np.int64)
    sdf._nearest_seed(seed, fi, fj)
    si, sj = np.nonzero(seed)
    gi, gj = np.meshgrid(np.arange(37), np.arange(37), indexing="ij")
    brute = np.min((gi[..., None] - si) ** 2 + (gj[..., None] - sj) ** 2, axis=-1)
    assert np.all(seed[fi, fj])
    np.testing.assert_array_equal((gi - fi) ** 2 + (gj - fj) ** 2, brute)
    np.testing.assert_allclose(np.sqrt(brute), distance_transform_edt(~seed))  # scipy agrees


def test_empty_slices_read_far():
    values = sdf.signed_distance_grids([], [], 2, np.zeros((2, 2)), [0.1, 0.1], 11)
    assert np.all(values == sdf.SDF_FAR)


@pytest.mark.parametrize("name", list(SHAPES))
def test_grid_distances_are_within_half_a_cell(name):
    """The margins assume the humans' grids overestimate the distance by at most half a cell near the clearance
    threshold (safeplan.planners.collision); both lookups (bilinear: spline planner; cubic: NLP) are checked."""
    geom = SHAPES[name]
    stack = sdf.human_sdf_stack([[geom]], np.zeros((1, 2)), [2.5], pad=0.8, size=41)
    h = stack.spacing[0]
    rng = np.random.default_rng(0)
    pts = rng.uniform(-2.0, 2.0, (6000, 2))
    truth = signed_distance(geom, pts)
    band = (truth > 0.1) & (truth < 0.6)  # where the clearance rows are decided
    for lookup in (stack.lookup, stack.lookup_cubic):
        est = lookup(pts[:, None, :])[:, 0]
        over = np.max(est[band] - truth[band])
        assert over <= 0.51 * h, (name, lookup.__name__, over, h)
        assert np.max(truth[band] - est[band]) < 1.0 * h  # and it is not needlessly conservative
        # every point inside the set reads as inside (or within a cell of the boundary)
        inside = truth < -h
        assert np.all(est[inside] < 0)


def test_obstacle_grid_is_exact_at_the_nodes():
    geom = shapely.union_all([box(0.5, 0.5, 1.0, 2.0), SHAPES["u shape"]])
    grid = sdf.obstacle_sdf(geom, [0.3, 0.4], 2.0, 33)
    gx, gy = node_grid(grid.origins[0], grid.spacing[0], 33)
    truth = signed_distance(geom, np.column_stack([gx.ravel(), gy.ravel()])).reshape(33, 33)
    np.testing.assert_allclose(grid.values[0], np.clip(truth, -sdf.SDF_FAR, sdf.SDF_FAR), atol=1e-9)


def test_windows_shrink_to_the_sets_and_far_points_read_far():
    geom = Point(3.0, 0.0).buffer(0.3)
    stack = sdf.human_sdf_stack([[geom], []], np.zeros((2, 2)), [4.0, 4.0], pad=0.7, size=41)
    assert stack.spacing[0] < stack.spacing[1]  # the window around the set is smaller than the reach square
    assert np.all(stack.values[1] == sdf.SDF_FAR)
    far = stack.lookup(np.array([[[-3.0, 0.0], [-3.0, 0.0]]]))[0]
    assert far[0] >= 0.7 - stack.spacing[0] and far[1] == sdf.SDF_FAR


def test_nlp_rows_evaluate_the_same_spline():
    """The CasADi rows of the NLP equal the numpy cubic lookup at the solution (same coefficients, same basis)."""
    from reach import Occupancy
    from safeplan import NLPPlanner
    from safeplan.plan import make_problem

    planner = NLPPlanner()
    occ = Occupancy.from_disks(np.arange(0, 4, 0.1), np.column_stack([np.full(40, 1.2), np.linspace(-1, 1, 40)]),
                               0.3)
    obstacles = [box(0.8, 0.8, 1.4, 1.4)]
    problem = make_problem(planner.robot, [0, 0, 0, 0.3], (2.5, 0.3), obstacles, [occ], 0.0)
    times = planner.plan_times(0.0)
    ctx = planner._prepare(problem, times)
    attempt = planner._attempt(problem, times, "cold", ctx)
    pos = attempt.diagnostics["spline_positions"][1:]
    solver = planner._solvers["cold"]
    g = solver.outputs["g"]
    x = solver.outputs["x"]
    n_free, n = planner._n_free, planner.n_steps
    rows_h = g[planner._rows["human"]]
    rows_o = g[planner._rows["obstacle"]]
    d_h = ctx["humans"].lookup_cubic(pos)
    d_o = ctx["obstacles"].lookup_cubic(pos[:, None, :])[:, 0]
    np.testing.assert_allclose(rows_h, d_h + x[n_free:n_free + n] - ctx["margin_h"], atol=1e-7)
    np.testing.assert_allclose(rows_o, d_o + x[n_free + n:] - ctx["margin_o"], atol=1e-7)
    assert math.isfinite(float(np.sum(rows_h)))


def test_the_sets_around_a_time_are_the_set_in_force_there():
    """`collision.sets_around` lists the sets whose union is `plan.set_at` (the exact check's semantics): before
    the range the first set, after it the last, at an output time that set, between two the pair."""
    from reach import Occupancy
    from safeplan.plan import set_at
    from safeplan.planners.collision import sets_around
    times = np.array([0.0, 0.25, 0.5, 0.75])
    occ = Occupancy.from_disks(times, np.column_stack([times * 2, np.zeros(4)]), 0.3)
    for t in [-1.0, 0.0, 1e-10, 0.1, 0.25, 0.25 + 5e-10, 0.3, 0.75 - 1e-10, 0.75, 2.0]:
        parts = sets_around(occ, t)
        assert 1 <= len(parts) <= 2
        assert shapely.union_all(parts).symmetric_difference(set_at(occ, t)).area < 1e-12, t


def test_layers_of_one_slice_rasterise_as_their_union():
    """Two overlapping sets passed as two layers of a slice give the grid of their union polygon (one layer)."""
    a, b = Point(0.0, 0.0).buffer(0.5), box(0.2, -0.2, 1.2, 0.3)
    origins, spacing = sdf.square_windows([[0.3, 0.0]], [1.5], 41)
    layered = sdf.signed_distance_grids([sdf.geometry_edges(a), sdf.geometry_edges(b)], [0, 0], 1, origins,
                                        spacing, 41)
    union = sdf.signed_distance_grids([sdf.geometry_edges(a.union(b))], [0], 1, origins, spacing, 41)
    np.testing.assert_array_equal(layered, union)
