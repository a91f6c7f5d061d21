"""Allowed controls: the true union of arcs (not the hull, heading 0 not special, arcs through pi), exact ends,
and a discrete mask that is never smaller than the true set."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from reach import (ArcSet, GoalDirectedHuman, ModelError, RationalIrrationalHuman, allowed_arcs, allowed_arcs_many,
                   allowed_mask)

TWO_PI = 2 * math.pi


def mixture(goals, sigma, belief, position):
    """Independent truth: the mixture density as a plain function (wrapped normals summed over 7 shifts)."""
    goals = np.asarray(goals, float)
    sig = np.broadcast_to(np.asarray(sigma, float), (len(goals),))
    mu = np.arctan2(goals[:, 1] - position[1], goals[:, 0] - position[0])

    def f(u):
        u = np.asarray(u, float)
        total = np.zeros_like(u)
        for p, m, s in zip(belief, mu, sig):
            d = np.mod(u - m + math.pi, TWO_PI) - math.pi
            total = total + p * sum(np.exp(-(d + TWO_PI * k) ** 2 / (2 * s * s)) for k in range(-3, 4)) / (
                math.sqrt(TWO_PI) * s)
        return total
    return f


def inside(arcs, u):
    return any((u - s) % TWO_PI <= e - s for s, e in arcs)


def test_paper_example_heading_zero_is_delta_likely():
    m = GoalDirectedHuman([(2, 2), (2, -2)], 0.6, math.pi / 4)
    arcs = allowed_arcs(m, 0.2, [0.5, 0.5], (0, 0))
    assert len(arcs) == 1 and inside(arcs, 0.0)
    (s, e), = arcs
    assert s == pytest.approx(-e, abs=1e-9)  # symmetric about 0
    f = mixture([(2, 2), (2, -2)], math.pi / 4, [0.5, 0.5], (0, 0))
    assert f(np.array([e]))[0] == pytest.approx(0.2, abs=1e-9)
    # independent root of f - δ
    assert e == pytest.approx(brentq(lambda u: f(np.array([u]))[0] - 0.2, 1.0, 2.0, xtol=1e-14), abs=1e-10)


def test_two_disjoint_arcs_not_their_hull():
    goals = [(0, 2), (0, -2)]
    m = GoalDirectedHuman(goals, 0.6, math.pi / 4)
    arcs = allowed_arcs(m, 0.2, [0.5, 0.5], (0, 0))
    assert len(arcs) == 2
    assert not inside(arcs, 0.0) and not inside(arcs, math.pi)
    assert inside(arcs, math.pi / 2) and inside(arcs, -math.pi / 2)
    f = mixture(goals, math.pi / 4, [0.5, 0.5], (0, 0))
    for s, e in arcs:
        for end in (s, e):
            truth = brentq(lambda u: f(np.array([u]))[0] - 0.2, end - 0.05, end + 0.05, xtol=1e-14)
            assert end == pytest.approx(truth, abs=1e-10)


def test_single_arc_through_pi_and_heading_zero_excluded():
    goals = [(-2, 2), (-2, -2)]
    m = GoalDirectedHuman(goals, 0.6, math.pi / 4)
    arcs = allowed_arcs(m, 0.2, [0.5, 0.5], (0, 0))
    assert len(arcs) == 1
    (s, e), = arcs
    assert 0 < s < math.pi < e < TWO_PI  # one arc running through pi, end past pi
    assert inside(arcs, math.pi) and inside(arcs, -math.pi) and inside(arcs, -3.0)
    assert not inside(arcs, 0.0)
    assert e - s == pytest.approx(2 * 1.3621206076351804, abs=1e-9)  # the mirror image of the paper's arc


def test_two_arcs_one_through_pi():
    m = GoalDirectedHuman([(-2, 0), (2, 0)], 0.6, math.pi / 4)
    arcs = allowed_arcs(m, 0.2, [0.5, 0.5], (0, 0))
    assert len(arcs) == 2
    assert inside(arcs, 0.0) and inside(arcs, math.pi) and not inside(arcs, math.pi / 2)
    assert all(-math.pi <= s < math.pi and s < e <= s + TWO_PI for s, e in arcs)
    assert arcs == sorted(arcs)


def test_extremes_and_callable():
    m = GoalDirectedHuman([(2, 2), (2, -2)], 0.6, math.pi / 4)
    assert allowed_arcs(m, 0.0, [0.5, 0.5], (0, 0)) == [(-math.pi, math.pi)]
    assert allowed_arcs(m, 0.6, [0.5, 0.5], (0, 0)) == []
    with pytest.raises(ModelError, match="δ"):
        allowed_arcs(m, -0.1, [0.5, 0.5], (0, 0))
    with pytest.raises(ModelError):
        allowed_arcs(m, 0.2, [0.5, 0.6], (0, 0))
    f = mixture([(2, 2), (2, -2)], math.pi / 4, [0.8, 0.2], (0.3, -0.5))
    a = allowed_arcs(f, 0.25)
    b = allowed_arcs(m, 0.25, [0.8, 0.2], (0.3, -0.5))
    np.testing.assert_allclose(np.array(a), np.array(b), atol=1e-10)
    # the uniform hypothesis alone: everything allowed below 1/(2 pi), nothing above
    r = RationalIrrationalHuman(0.1, 0.6)
    assert allowed_arcs(r, 0.15, [0.0, 1.0], (0, 0)) == [(-math.pi, math.pi)]
    assert allowed_arcs(r, 0.17, [0.0, 1.0], (0, 0)) == []


def test_narrow_arc_between_samples_is_found():
    r = RationalIrrationalHuman(0.1, 0.6, nominal_heading=0.05)
    peak = 0.5 / (math.sqrt(TWO_PI) * 0.1) + 0.5 / TWO_PI
    delta = peak - 1e-6
    half_width = math.sqrt(2 * 0.01 * 1e-6 / (0.5 / (math.sqrt(TWO_PI) * 0.1)))
    for arcs in (allowed_arcs(r, delta, [0.5, 0.5], (0, 0), n_samples=16),
                 allowed_arcs_many(r, [0.5, 0.5], [(0, 0)], delta, n_samples=16).to_lists()[0]):
        assert len(arcs) == 1
        (s, e), = arcs
        assert s == pytest.approx(0.05 - half_width, abs=1e-8) and e == pytest.approx(0.05 + half_width, abs=1e-8)
    mask = allowed_mask(r, [0.5, 0.5], [(0, 0)], delta, n_headings=16)
    assert mask.sum() == 1 and mask[0, 8]  # heading 0 = sample 8 of 16 from -pi


def test_vectorised_matches_scalar():
    rng = np.random.default_rng(3)
    m = GoalDirectedHuman([(2, 2), (2, -2), (-3, 0.5)], 0.6, [math.pi / 4, 0.5, 1.0])
    n = 60
    pos = rng.uniform(-3, 3, (n, 2))
    b = rng.dirichlet([1, 1, 1], n)
    deltas = rng.uniform(0.05, 0.35, n)
    for i in range(n):
        many = allowed_arcs_many(m, b[i:i + 1], pos[i:i + 1], deltas[i]).to_lists()[0]
        one = allowed_arcs(m, deltas[i], b[i], pos[i])
        assert len(many) == len(one)
        if one:
            np.testing.assert_allclose(np.array(many), np.array(one), atol=2e-10)
    arcs = allowed_arcs_many(m, b, pos, 0.2)
    assert arcs.starts.shape[0] == n
    for i, lst in enumerate(arcs.to_lists()):
        one = allowed_arcs(m, 0.2, b[i], pos[i])
        assert len(lst) == len(one)


def test_arcset_helpers():
    arcs = ArcSet(np.array([[-2.0, 2.5], [-math.pi, np.nan], [np.nan, np.nan]]),
                  np.array([[-1.0, 3.5], [math.pi, np.nan], [np.nan, np.nan]]))
    assert arcs.counts.tolist() == [2, 1, 0]
    np.testing.assert_allclose(arcs.measure, [2.0, TWO_PI, 0.0])
    c = arcs.contains(np.array([-1.5, 0.0, 3.0, -3.0]))
    assert c[0].tolist() == [True, False, True, True] and c[1].all() and not c[2].any()
    proj = arcs.project(np.array([0.0, 1.0, 0.0]), margin=0.1)
    assert proj[0] == pytest.approx(-1.1) and proj[1] == pytest.approx(1.0) and np.isnan(proj[2])
    rng = np.random.default_rng(0)
    draws = np.array([arcs.sample_uniform(rng, margin=0.1) for _ in range(2000)])
    assert arcs.contains(draws[:, 0][None, :])[0].all()
    share = np.mean((draws[:, 0] > -2) & (draws[:, 0] < -1))
    assert share == pytest.approx(0.5, abs=0.05)
    assert np.all(np.isnan(draws[:, 2]))


def test_mask_superset_paper_case():
    m = GoalDirectedHuman([(0, 2), (0, -2)], 0.6, math.pi / 4)
    mask = allowed_mask(m, [0.5, 0.5], [(0, 0)], 0.2, n_headings=32)[0]
    u = -math.pi + TWO_PI * np.arange(32) / 32
    arcs = allowed_arcs(m, 0.2, [0.5, 0.5], (0, 0))
    for j in range(32):
        meets = any(inside(arcs, x) for x in np.linspace(u[j] - math.pi / 32, u[j] + math.pi / 32, 201))
        assert mask[j] == meets


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2 ** 31 - 1), k=st.integers(2, 3), n_headings=st.sampled_from([16, 24, 64]),
       rel_delta=st.floats(0.0, 1.05), log_sigma=st.floats(math.log(0.04), math.log(1.5)), hidden=st.booleans())
def test_mask_is_never_smaller_than_the_true_set(seed, k, n_headings, rel_delta, log_sigma, hidden):
    rng = np.random.default_rng(seed)
    goals = rng.uniform(-4, 4, (k, 2))
    sigma = np.exp(log_sigma + rng.uniform(-0.5, 0.5, k))
    belief = rng.dirichlet(np.ones(k))
    pos = rng.uniform(-2, 2, 2)
    f = mixture(goals, sigma, belief, pos)
    fine = np.linspace(-math.pi, math.pi, 2 ** 17, endpoint=False)
    dens = f(fine)
    delta = rel_delta * dens.max()
    if hidden:
        # the hard case: δ above every value at the samples and midpoints but below the true peak
        probes = f(-math.pi - math.pi / n_headings + math.pi / n_headings * np.arange(2 * n_headings))
        delta = probes.max() + min(rel_delta, 1.0) * (dens.max() - probes.max())
    model = GoalDirectedHuman(goals, 0.6, sigma)
    mask = allowed_mask(model, belief, pos, delta, n_headings=n_headings)[0]
    spacing = TWO_PI / n_headings
    # each fine heading belongs to the neighbourhood of its nearest sample(s)
    pos_in = (fine + math.pi) / spacing
    nearest = np.mod(np.round(pos_in).astype(int), n_headings)
    # a heading tied with δ up to rounding (rel_delta = 0 puts δ exactly on a probe) is no counterexample
    allowed_fine = dens >= delta * (1 + 1e-9)
    assert mask[nearest[allowed_fine]].all(), "a δ-likely heading's sample is missing from the mask"
    # and the mask is not much larger: every masked sample's neighbourhood (widened by 1e-3 rad) holds a
    # heading with density >= δ - 1e-9
    for j in np.nonzero(mask)[0]:
        centre = -math.pi + j * spacing
        near = np.abs(np.mod(fine - centre + math.pi, TWO_PI) - math.pi) <= spacing / 2 + 1e-3
        assert np.any(dens[near] >= delta - 1e-9)
