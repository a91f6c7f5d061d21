"""The BA-FRS predictor against independent truths: Monte-Carlo δ-likely paths, the full FRS, the paper's facts."""
import numpy as np
import pytest
import shapely

import reach
from reach.goal_directed_human import GoalDirectedHuman

PAPER_GOALS = [(2.0, 2.0), (2.0, -2.0)]
TIMES = np.linspace(0.0, 1.5, 16)


def delta_likely_paths(human, position, belief, times, delta, gamma=1.0, n=400, seed=0, dt=0.01):
    """Monte-Carlo paths whose heading is δ-likely under the current belief at every instant.

    Written independently of reach.bafrs: headings on a fine circle grid (0.5 degrees), the belief
    integrated by explicit Euler substeps. Half the paths steer toward a fixed random direction (the
    allowed heading nearest to it: they probe the set's extremes), half redraw a random allowed heading
    every 0.1 s. Returns positions (n, len(times), 2).
    """
    rng = np.random.default_rng(seed)
    heads = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    K = human.n_lambda
    x = np.tile(np.asarray(position, float), (n, 1))
    b = np.tile(np.asarray(belief, float), (n, 1))
    target = rng.uniform(-np.pi, np.pi, n)
    steer = np.arange(n) < n // 2
    current = target.copy()
    out = np.empty((n, len(times), 2))
    out[:, 0] = x
    t, k, last_draw = times[0], 1, -1.0
    while k < len(times):
        L = human.likelihood(heads, x)                # (n, H, K)
        mix = np.einsum("nhk,nk->nh", L, b)
        allowed = mix >= delta
        if t - last_draw >= 0.1 - 1e-12:
            last_draw = t
            r = rng.random((n, len(heads))) * allowed
            current = np.where(steer, current, heads[np.argmax(r, axis=1)])
        # the allowed heading nearest to the path's wish
        dist = np.abs(np.angle(np.exp(1j * (heads[None, :] - current[:, None]))))
        dist = np.where(allowed, dist, np.inf)
        j = np.argmin(dist, axis=1)
        u = heads[j]
        lj = L[np.arange(n), j]                        # (n, K)
        post = lj * b / np.sum(lj * b, axis=1, keepdims=True)
        h = min(dt, times[k] - t)
        x = x + h * human.speed * np.stack([np.cos(u), np.sin(u)], 1)
        b = b + h * gamma * (post - b)
        t += h
        if t >= times[k] - 1e-12:
            out[:, k] = x
            k += 1
    return out


def share_inside(occ, paths, times):
    inside = [occ.contains(paths[:, k], t) for k, t in enumerate(times)]
    return float(np.mean(inside)), float(np.mean(inside[-1]))


@pytest.fixture(scope="module")
def human():
    return GoalDirectedHuman(goals=PAPER_GOALS, speed=0.6, sigma=np.pi / 4)


@pytest.mark.parametrize("prior,delta", [(0.9, 0.2), (0.5, 0.1), (0.8, 0.3), (0.5, 0.2)])
def test_contains_delta_likely_monte_carlo_paths(human, prior, delta):
    pred = reach.BAFRSPredictor(human, delta=delta)
    occ = pred.predict((0.0, 0.0), (prior, 1 - prior), TIMES)
    paths = delta_likely_paths(human, (0.0, 0.0), (prior, 1 - prior), TIMES, delta, n=400, seed=1)
    all_times, final = share_inside(occ, paths, TIMES)
    assert all_times >= 0.99, f"only {all_times:.3f} of the δ-likely path points inside"
    assert final >= 0.99


def test_contains_paths_three_goals_four_d():
    human3 = GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0), (-2.5, 0.0)], speed=0.6, sigma=np.pi / 4)
    times = np.linspace(0.0, 1.0, 6)
    pred = reach.BAFRSPredictor(human3, delta=0.1, cell=0.15, r0=0.11, belief_cells=17)
    belief = (0.6, 0.3, 0.1)
    occ = pred.predict((0.5, -0.5), belief, times)
    assert pred.last_solution.values.ndim == 5  # (T, x, y, P1, P2)
    paths = delta_likely_paths(human3, (0.5, -0.5), belief, times, 0.1, n=300, seed=2)
    all_times, _ = share_inside(occ, paths, times)
    assert all_times >= 0.99


def test_delta_zero_is_full_frs_and_larger_delta_smaller(human):
    cell = 0.1
    # the same outward margin (one cell) on both, so the sets compare like for like
    frs = reach.FullFRSPredictor(speed=0.6, margin=cell).predict((0.0, 0.0), None, TIMES)
    occs = {d: reach.BAFRSPredictor(human, delta=d).predict((0.0, 0.0), (0.8, 0.2), TIMES)
            for d in (0.0, 0.05, 0.2)}
    cell = 0.1
    # δ = 0: every heading has positive density, the BA-FRS is the full FRS within a grid cell
    for k in (5, 10, 15):
        a, b = occs[0.0].sets[k], frs.sets[k]
        assert a.hausdorff_distance(b) <= 1.5 * cell
    for k in range(1, len(TIMES)):
        # a larger δ never gives a larger set (within a quarter cell: the local dissipation differs), and
        # every BA-FRS lies inside the full FRS
        assert occs[0.2].sets[k].difference(occs[0.05].sets[k].buffer(0.25 * cell)).area < 1e-6
        assert occs[0.05].sets[k].difference(frs.sets[k].buffer(0.25 * cell)).area < 1e-6
    assert occs[0.2].sets[-1].area < 0.8 * occs[0.05].sets[-1].area


def test_full_frs_is_the_growing_disk():
    occ = reach.FullFRSPredictor(speed=0.6, r0=0.2).predict((1.0, -2.0), None, TIMES)
    final = occ.sets[-1]
    exact = shapely.Point(1.0, -2.0).buffer(0.2 + 0.6 * 1.5, quad_segs=64)
    assert final.contains(exact)
    assert final.hausdorff_distance(exact) <= 0.1 + 1e-9  # about 1.1 m radius, within a cell


def test_misspecified_goal_walk_is_inside(human):
    """Paper: prior (0.5, 0.5), δ = 0.2; walking straight along +x is δ-likely (density 0.308 at the origin)."""
    occ = reach.BAFRSPredictor(human, delta=0.2).predict((0.0, 0.0), (0.5, 0.5), TIMES)
    walk = np.stack([0.6 * TIMES, np.zeros_like(TIMES)], 1)
    for k, t in enumerate(TIMES):
        assert occ.contains(walk[k:k + 1], t)[0], f"the walk at t={t} is outside"


def _upper_over_lower(geom):
    up = geom.intersection(shapely.box(-9, 0, 9, 9)).area
    return up / geom.intersection(shapely.box(-9, -9, 9, 0)).area


def test_biased_toward_likelier_goal(human):
    """The paper's figure 3: with a prior on g1 = (2, 2) the set leans toward it, more so for a larger δ."""
    # the shape of the set with the xy margin (the belief-resolution allowance, the same in every direction,
    # would dilute the lean it measures)
    sym = reach.BAFRSPredictor(human, delta=0.2, belief_margin=0.0).predict((0.0, 0.0), (0.5, 0.5), TIMES).sets[-1]
    assert abs(_upper_over_lower(sym) - 1.0) < 0.02          # symmetric goals, symmetric prior
    mild = reach.BAFRSPredictor(human, delta=0.2, belief_margin=0.0).predict((0.0, 0.0), (0.9, 0.1), TIMES).sets[-1]
    strong = reach.BAFRSPredictor(human, delta=0.3, belief_margin=0.0).predict((0.0, 0.0), (0.8, 0.2),
                                                                             TIMES).sets[-1]
    # (the sets are clipped to the exact full-FRS disk, which trims the margin most at the front, toward the
    # likelier goal: 1.24 and 1.83 here against 1.28 and 2.18 unclipped)
    assert _upper_over_lower(mild) > 1.15
    assert _upper_over_lower(strong) > 1.6
    assert _upper_over_lower(strong) > _upper_over_lower(mild) + 0.3
    assert strong.centroid.x > 0.3 and strong.centroid.y > 0.15


def test_prediction_is_translation_invariant():
    """A person far from the origin is predicted just as well: the grid window follows them."""
    human = GoalDirectedHuman(goals=[(0.0, 0.0), (4.0, 0.0)], speed=0.6, sigma=np.pi / 4)
    far = GoalDirectedHuman(goals=[(100.0, 50.0), (104.0, 50.0)], speed=0.6, sigma=np.pi / 4)
    a = reach.BAFRSPredictor(human, delta=0.1).predict((2.0, 1.0), (0.7, 0.3), TIMES).sets[-1]
    b = reach.BAFRSPredictor(far, delta=0.1).predict((102.0, 51.0), (0.7, 0.3), TIMES).sets[-1]
    b = shapely.affinity.translate(b, -100.0, -50.0)
    assert a.symmetric_difference(b).area < 0.02 * a.area


@pytest.mark.parametrize("kwargs,match", [
    (dict(belief=(0.5, 0.6)), "belief"),
    (dict(position=(np.nan, 0.0)), "position"),
    (dict(times=[0.0, 0.0]), "times"),
])
def test_bad_prediction_input(human, kwargs, match):
    args = dict(position=(0.0, 0.0), belief=(0.5, 0.5), times=TIMES)
    args.update(kwargs)
    with pytest.raises(reach.ReachError, match=match):
        reach.BAFRSPredictor(human, delta=0.1).predict(**args)


def test_bad_predictor_settings(human):
    with pytest.raises(reach.ReachError, match="delta"):
        reach.BAFRSPredictor(human, delta=-0.1)
    with pytest.raises(reach.ReachError, match="speed"):
        reach.FullFRSPredictor(speed=-1.0)
    grid = reach.Grid((-4, -4, 0), (4, 4, 1), (81, 81, 21))
    with pytest.raises(reach.ReachError, match="outside"):
        reach.BAFRSPredictor(human, delta=0.1, grid=grid).predict((10.0, 0.0), (0.5, 0.5), TIMES)


@pytest.mark.parametrize("prior,delta", [(0.9, 0.2), (0.5, 0.3)])
def test_contains_edge_following_paths(human, prior, delta):
    """The library's sampler, with paths that follow the allowed arcs' ends (the extreme belief moves)."""
    belief = (prior, 1 - prior)
    pos, _, info = reach.sample_delta_likely_paths(human, (0.0, 0.0), belief, TIMES, delta, n=600,
                                                   rng=np.random.default_rng(5), return_info=True)
    valid = info["valid"]
    assert valid.sum() > 300
    occ = reach.BAFRSPredictor(human, delta=delta).predict((0.0, 0.0), belief, TIMES)
    inside = np.mean([occ.contains(pos[valid, k], t) for k, t in enumerate(TIMES)])
    assert inside >= 0.99, f"only {inside:.3f} of the valid δ-likely path points inside"


def test_initial_disk_too_small_for_the_grid_is_refused(human):
    """A disk that may hold no grid node would give an empty (unsafe) prediction: a clear error instead."""
    with pytest.raises(reach.ReachError, match="r0"):
        reach.BAFRSPredictor(human, delta=0.1, cell=0.2, r0=0.1)
    with pytest.raises(reach.ReachError, match="r0"):
        reach.FullFRSPredictor(speed=0.6, cell=0.2, r0=0.1)
    # half a diagonal is enough: the set is never empty, wherever the person stands between nodes
    pred = reach.BAFRSPredictor(human, delta=0.1, cell=0.2, r0=0.15, belief_cells=21)
    for pos in [(0.1, 0.1), (0.05, -0.13), (0.0, 0.0)]:
        assert not pred.predict(pos, (0.5, 0.5), TIMES).sets[1].is_empty


def test_no_likely_heading_allows_every_heading(human):
    """δ above every mixture density (no heading is δ-likely): nothing can be excluded, so the BA-FRS is the
    full FRS (never a person frozen in place, never an empty set)."""
    occ = reach.BAFRSPredictor(human, delta=0.45).predict((0.0, 0.0), (0.5, 0.5), TIMES)
    for k in range(1, len(TIMES)):
        # the exact full FRS, less a tenth of a cell (the scheme's lag beyond the margin)
        disk = shapely.Point(0.0, 0.0).buffer(0.1 + 0.6 * TIMES[k] - 0.01)
        assert occ.sets[k].contains(disk)


def test_mixing_toward_a_uniform_belief_holds_the_monte_carlo_paths():
    """k(P) = rate (ref - P) with no observations (gamma 0): the belief relaxes from certainty in goal 1 toward
    (0.5, 0.5) as 0.5 + 0.5 exp(-rate t); every δ-likely path of that belief stays inside, and the mixing changes
    the set (the arc toward goal 1 narrows, one toward goal 2 opens once P_2 max density passes δ)."""
    human = reach.GoalDirectedHuman([(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 8)
    times = np.linspace(0.0, 1.5, 7)
    mix = reach.MixingToward((0.5, 0.5), rate=1.0)
    common = dict(delta=0.3, gamma=0.0, cell=0.1, belief_cells=21, r0=0.15)
    plain = reach.BAFRSPredictor(human, **common).predict((0.0, 0.0), (1.0, 0.0), times)
    mixed = reach.BAFRSPredictor(human, intrinsic=mix, **common).predict((0.0, 0.0), (1.0, 0.0), times)
    pos, bel = reach.sample_delta_likely_paths(human, (0.0, 0.0), (1.0, 0.0), times, 0.3, gamma=0.0, n=300,
                                               rng=np.random.default_rng(0), intrinsic=mix)
    assert np.allclose(bel[:, -1, 0], 0.5 + 0.5 * np.exp(-1.5), atol=1e-6)
    for k, t in enumerate(times):
        assert np.mean(shapely.contains(mixed.at(t), shapely.points(pos[:, k]))) >= 0.99
    assert mixed.at(1.5).symmetric_difference(plain.at(1.5)).area > 0.1


def test_an_intrinsic_change_the_kernel_cannot_represent_is_refused():
    human = reach.GoalDirectedHuman([(2.0, 2.0), (2.0, -2.0)])
    with pytest.raises(reach.ModelError, match="MixingToward"):
        reach.BAFRSPredictor(human, delta=0.1, intrinsic=object()).predict((0, 0), (0.5, 0.5), [0.0, 0.5])


@pytest.mark.parametrize("belief_cells", [5, 11, 21])
@pytest.mark.parametrize("belief", [(0.0, 1.0), (1e-3, 1.0 - 1e-3)])
def test_irrational_person_on_a_coarse_belief_grid_reaches_the_whole_disk(belief_cells, belief):
    """A person believed irrational (P(rational) at the belief axis' end) may take any heading and stays believed
    irrational (any heading is likely, the belief hardly moves), so the BA-FRS is the disk r0 + v t (closed form).
    On coarse belief grids the initial belief box would have an edge on a node (zero thickness along the belief
    axis) without its half-cell growth; the set then grew at 0.9 of the speed, 0.17 m short at 1.5 s."""
    human = reach.RationalIrrationalHuman(sigma=0.25, speed=1.0, nominal_heading=0.0)
    occ = reach.BAFRSPredictor(human, delta=0.1, gamma=1.0, cell=0.1, belief_cells=belief_cells,
                               r0=0.2).predict((0.0, 0.0), belief, np.array([0.0, 0.5, 1.0, 1.5]))
    for t, g in zip(occ.times, occ.sets):
        radius = 0.2 + 1.0 * t
        ring = [(radius * np.cos(a), radius * np.sin(a)) for a in np.linspace(0, 2 * np.pi, 72, endpoint=False)]
        # every point of the true set's boundary is within half a cell of the predicted set
        assert max(g.distance(shapely.Point(p)) for p in ring) <= 0.05, (belief_cells, belief, t)
