"""Human heading models: normalisation, symmetry, the paper's numbers, sampling, validation."""
import math

import numpy as np
import pytest

import reach
from reach import GoalDirectedHuman, ModelError, RationalIrrationalHuman
from reach.wrapped_normal import wrapped_normal_curvature_bound


def fourier_wrapped_normal(d, sigma, n_terms=400):
    """Independent truth: WN(d; sigma) = (1/2pi) (1 + 2 sum_n exp(-n^2 sigma^2/2) cos(n d))."""
    n = np.arange(1, n_terms + 1)
    d = np.asarray(d, dtype=float)
    return (1 + 2 * np.sum(np.exp(-0.5 * (n * sigma) ** 2) * np.cos(np.multiply.outer(d, n)), axis=-1)) / (2 * math.pi)


PAPER = GoalDirectedHuman([(2, 2), (2, -2)], speed=0.6, sigma=math.pi / 4)


@pytest.mark.parametrize("sigma", [0.05, 0.1, 0.3, math.pi / 4, math.pi / 2, 3.0, 10.0])
def test_wrapped_normal_matches_fourier_series(sigma):
    d = np.linspace(-math.pi, math.pi, 1001)
    model = GoalDirectedHuman([(1, 0), (0, 1)], 1.0, sigma)
    lik = model.likelihood(d, [(0, 0)])[0, :, 0]  # goal (1, 0): mu = 0, so the offset is the heading
    np.testing.assert_allclose(lik, fourier_wrapped_normal(d, sigma), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(reach.wrapped_normal_pdf(d, sigma), fourier_wrapped_normal(d, sigma), rtol=1e-12,
                               atol=1e-14)


@pytest.mark.parametrize("model", [
    PAPER,
    GoalDirectedHuman([(3, 1), (-2, 5), (0, -4)], 1.2, [0.05, 0.7, 2.5]),
    RationalIrrationalHuman(0.1, 0.6),
    RationalIrrationalHuman(1.0, 0.6, goal=(4, -3)),
])
def test_likelihood_integrates_to_one(model):
    n = 4096
    u = -math.pi + 2 * math.pi * np.arange(n) / n  # the periodic trapezoid rule: spectrally accurate
    positions = np.array([[0, 0], [1.5, -2.0], [-3.0, 0.7]])
    lik = model.likelihood(u, positions)
    assert lik.shape == (3, n, model.n_lambda) and lik.dtype == np.float64
    np.testing.assert_allclose(lik.sum(axis=1) * (2 * math.pi / n), 1.0, rtol=1e-12)
    assert np.all(lik >= 0)


def test_wrapped_symmetry_and_periodicity():
    pos = np.array([[0.3, -0.4]])
    mu = PAPER.mean_headings(pos)[0]
    d = np.linspace(0, math.pi, 50)
    for k in range(2):
        plus = PAPER.likelihood(mu[k] + d, pos)[0, :, k]
        minus = PAPER.likelihood(mu[k] - d, pos)[0, :, k]
        np.testing.assert_allclose(plus, minus, rtol=1e-12)
    u = np.linspace(-3, 3, 31)
    np.testing.assert_allclose(PAPER.likelihood(u + 2 * math.pi, pos), PAPER.likelihood(u, pos), rtol=1e-12)
    np.testing.assert_allclose(PAPER.likelihood(u - 6 * math.pi, pos), PAPER.likelihood(u, pos), rtol=1e-12)


def test_paper_numbers():
    # the peak of N(0, (pi/4)^2) is 1/(sqrt(2 pi) pi/4) = 0.508
    peak = PAPER.likelihood([math.pi / 4], [(0, 0)])[0, 0, 0]
    assert peak == pytest.approx(1 / (math.sqrt(2 * math.pi) * math.pi / 4), rel=1e-12)
    assert round(peak, 3) == 0.508
    # heading 0 at the origin with prior (0.5, 0.5): 0.308, so δ-likely for δ = 0.2
    mix = PAPER.mixture_density([0.0], [(0, 0)], [0.5, 0.5])[0, 0]
    assert round(mix, 3) == 0.308
    assert mix == pytest.approx(0.5079490874739278 * math.exp(-0.5), rel=1e-9)


def test_mean_headings_and_pairs():
    pos = np.array([[0, 0], [2, 0], [1, 1]])
    mu = PAPER.mean_headings(pos)
    np.testing.assert_allclose(mu[0], [math.pi / 4, -math.pi / 4])
    np.testing.assert_allclose(mu[1], [math.pi / 2, -math.pi / 2])
    np.testing.assert_allclose(mu[2], [math.atan2(1, 1), math.atan2(-3, 1)])
    u = np.array([0.1, -2.0, 3.0])
    table = PAPER.likelihood(u, pos)
    pairs = PAPER.likelihood_at(u, pos)
    np.testing.assert_allclose(pairs, table[np.arange(3), np.arange(3)], rtol=1e-14)


def test_at_a_goal_the_density_is_uniform():
    lik = PAPER.likelihood([0.0, 1.0, -2.0], [(2, 2)])
    np.testing.assert_allclose(lik[0, :, 0], 1 / (2 * math.pi))
    assert np.isnan(PAPER.mean_headings([(2, 2)])[0, 0])
    assert np.isfinite(PAPER.mean_headings([(2, 2)])[0, 1])
    rng = np.random.default_rng(0)
    assert -math.pi <= PAPER.sample_heading((2, 2), 0, rng) < math.pi


def test_rational_irrational():
    m = RationalIrrationalHuman(sigma=0.1, speed=0.6)
    lik = m.likelihood([0.0, 0.5, math.pi], [(5, 5)])[0]
    np.testing.assert_allclose(lik[:, 1], 1 / (2 * math.pi))
    assert lik[0, 0] == pytest.approx(1 / (math.sqrt(2 * math.pi) * 0.1))
    assert lik[1, 0] == pytest.approx(math.exp(-12.5) / (math.sqrt(2 * math.pi) * 0.1))
    toward = RationalIrrationalHuman(sigma=0.2, speed=0.6, goal=(0, 3))
    np.testing.assert_allclose(toward.mean_headings([(0, 0)])[0, 0], math.pi / 2)
    assert np.isnan(toward.mean_headings([(0, 0)])[0, 1])


@pytest.mark.parametrize("lam", [0, 1])
def test_samples_follow_the_density(lam):
    rng = np.random.default_rng(1)
    pos = np.array([0.5, -0.2])
    n = 200_000
    u = PAPER.sample_headings(np.repeat(pos[None], n, 0), np.full(n, lam), rng)
    assert np.all((u >= -math.pi) & (u < math.pi))
    edges = np.linspace(-math.pi, math.pi, 73)
    hist, _ = np.histogram(u, edges)
    fine = np.linspace(-math.pi, math.pi, 72 * 50 + 1)
    dens = PAPER.likelihood(fine, pos[None])[0, :, lam]
    expected = np.array([np.trapezoid(dens[i * 50:(i + 1) * 50 + 1], fine[i * 50:(i + 1) * 50 + 1])
                         for i in range(72)]) * n
    assert np.max(np.abs(hist - expected) / np.sqrt(expected + 1)) < 5


def test_rational_irrational_samples():
    rng = np.random.default_rng(2)
    m = RationalIrrationalHuman(sigma=0.1, speed=0.6, nominal_heading=1.0)
    n = 100_000
    u0 = m.sample_headings(np.zeros((n, 2)), np.zeros(n, int), rng)
    u1 = m.sample_headings(np.zeros((n, 2)), np.ones(n, int), rng)
    assert abs(np.mean(u0) - 1.0) < 0.002 and abs(np.std(u0) - 0.1) < 0.002
    assert abs(np.mean(u1)) < 0.03 and abs(np.std(u1) - math.pi / math.sqrt(3)) < 0.01


def test_curvature_bound_is_an_upper_bound():
    for sigma in [0.1, 0.5, math.pi / 4, 2.0]:
        d = np.linspace(-math.pi, math.pi, 20001)
        f = fourier_wrapped_normal(d, sigma)
        second = np.gradient(np.gradient(f, d), d)
        assert np.max(np.abs(second[5:-5])) <= wrapped_normal_curvature_bound(sigma) * 1.001


@pytest.mark.parametrize("make", [
    lambda: GoalDirectedHuman([(2, 2)], 0.6, 0.5),
    lambda: GoalDirectedHuman([(2, 2), (2, -2)], 0.0, 0.5),
    lambda: GoalDirectedHuman([(2, 2), (2, -2)], -1.0, 0.5),
    lambda: GoalDirectedHuman([(2, 2), (2, -2)], 0.6, 0.0),
    lambda: GoalDirectedHuman([(2, 2), (2, -2)], 0.6, [0.5, -0.1]),
    lambda: GoalDirectedHuman([(2, 2), (2, -2)], 0.6, [0.5, 0.5, 0.5]),
    lambda: GoalDirectedHuman([(2, np.nan), (2, -2)], 0.6, 0.5),
    lambda: GoalDirectedHuman([(2, 2), (2, -2)], np.nan, 0.5),
    lambda: RationalIrrationalHuman(sigma=-0.1),
    lambda: RationalIrrationalHuman(sigma=0.1, speed=0),
    lambda: RationalIrrationalHuman(sigma=0.1, nominal_heading=np.nan),
])
def test_bad_models_raise(make):
    with pytest.raises(ModelError):
        make()


def test_bad_inputs_raise():
    with pytest.raises(ModelError, match="finite"):
        PAPER.likelihood([0.0], [(np.nan, 0)])
    with pytest.raises(ModelError, match="finite"):
        PAPER.likelihood([np.nan], [(0, 0)])
    with pytest.raises(ModelError, match="shape"):
        PAPER.likelihood([0.0], [(0, 0, 0)])
    with pytest.raises(ModelError, match="out of range"):
        PAPER.sample_heading((0, 0), 2, np.random.default_rng(0))
    with pytest.raises(ModelError):
        PAPER.likelihood_at([0.0, 1.0], [(0, 0)] * 3)
    with pytest.raises(reach.ReachError):  # a ModelError is a ReachError and a ValueError
        GoalDirectedHuman([(0, 0)], 0.6, 0.5)


@pytest.mark.parametrize("model", [GoalDirectedHuman(goals=[(2.0, 0.0), (0.0, 2.0)], speed=1.0, sigma=0.5),
                                   RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=0.0)])
def test_likelihood_at_refuses_unpaired_headings_and_positions(model):
    """likelihood_at pairs heading n with position n: three headings with two positions is a ModelError naming
    both counts, and paired inputs give one row per pair, each a density (>= 0) per hypothesis."""
    with pytest.raises(ModelError, match="got 2 and 3"):
        model.likelihood_at([0.0, 0.5, 1.0], [(0.0, 0.0), (1.0, 0.0)])
    out = model.likelihood_at([0.0, 0.5], [(0.0, 0.0), (1.0, 0.0)])
    assert out.shape == (2, model.n_lambda) and np.all(out >= 0.0)
