"""The Bayesian grid predictor against the Monte-Carlo sampler of the same model, and its bookkeeping."""
import math

import numpy as np
import pytest

from reach import (BayesPredictor, GoalDirectedHuman, Grid, GridError, ModelError, Occupancy, RationalIrrationalHuman,
                   ReachError, mass_threshold, sample_trajectories)

PAPER = GoalDirectedHuman([(2, 2), (2, -2)], speed=0.6, sigma=math.pi / 4)
TIMES = np.linspace(0.0, 1.5, 16)


@pytest.fixture(scope="module")
def paper_predictor():
    return BayesPredictor(PAPER, mass=0.95)


@pytest.mark.parametrize("prior", [[0.5, 0.5], [0.9, 0.1]])
def test_95_percent_set_holds_95_percent_of_sampled_points(paper_predictor, prior):
    occ = paper_predictor.predict((0, 0), prior, TIMES + 3.0)
    assert isinstance(occ, Occupancy) and np.allclose(occ.times, TIMES + 3.0)
    rng = np.random.default_rng(10)
    X = sample_trajectories(PAPER, (0, 0), prior, TIMES, 20000, rng, initial_radius=0.1)
    for k in (2, 5, 10, 15):
        share = occ.contains(X[:, k], TIMES[k] + 3.0).mean()
        assert 0.92 <= share <= 0.985, (k, share)
    # the sets grow and, for the split prior, split toward the goals
    assert np.all(np.diff(occ.areas()[1:]) > 0)


def test_distribution_moments_match_monte_carlo(paper_predictor):
    grid, probs, per_lambda = paper_predictor.distribution((0, 0), [0.7, 0.3], TIMES)
    rng = np.random.default_rng(11)
    X, lam = sample_trajectories(PAPER, (0, 0), 0, TIMES, 20000, rng, initial_radius=0.1, return_lambdas=True)
    gx, gy = grid.mesh()
    p = per_lambda[0, -1]
    mean = np.array([(p * gx).sum(), (p * gy).sum()])
    np.testing.assert_allclose(mean, X[:, -1].mean(0), atol=0.01)
    cov = np.array([[(p * gx * gx).sum(), (p * gx * gy).sum()], [(p * gx * gy).sum(), (p * gy * gy).sum()]]) \
        - np.outer(mean, mean)
    mc_cov = np.cov(X[:, -1].T)
    # the grid adds a little numerical diffusion (bilinear splatting), never less spread
    assert np.all(np.diag(cov) >= np.diag(mc_cov) * 0.97)
    np.testing.assert_allclose(cov, mc_cov, atol=0.004)


def test_mass_is_conserved_and_mixed_by_the_belief(paper_predictor):
    grid, probs, per_lambda = paper_predictor.distribution((0.3, -0.2), [0.25, 0.75], TIMES)
    assert probs.shape == (16,) + grid.shape and per_lambda.shape == (2, 16) + grid.shape
    np.testing.assert_allclose(per_lambda.sum(axis=(2, 3)), 1.0, atol=1e-12)
    np.testing.assert_allclose(probs.sum(axis=(1, 2)), 1.0, atol=1e-12)
    assert probs.min() >= 0
    np.testing.assert_allclose(probs, 0.25 * per_lambda[0] + 0.75 * per_lambda[1], atol=1e-15)
    _, probs_one, per_one = paper_predictor.distribution((0.3, -0.2), [1.0, 0.0], TIMES)
    np.testing.assert_allclose(probs_one, per_lambda[0], atol=1e-15)
    # the window is centred on the person
    assert grid.axes[0][len(grid.axes[0]) // 2] == pytest.approx(0.3)


def test_output_times_between_steps():
    pred = BayesPredictor(PAPER, dt=0.1)
    times = np.array([0.0, 0.05, 0.17, 0.6, 1.234])
    occ = pred.predict((0, 0), [0.6, 0.4], times)
    rng = np.random.default_rng(12)
    X = sample_trajectories(PAPER, (0, 0), [0.6, 0.4], times, 20000, rng, initial_radius=0.1)
    for k in range(2, len(times)):
        share = occ.contains(X[:, k], times[k]).mean()
        assert 0.92 <= share <= 0.99, (k, share)


def test_rational_irrational_model():
    m = RationalIrrationalHuman(sigma=0.1, speed=0.6, nominal_heading=0.3)
    pred = BayesPredictor(m)
    occ = pred.predict((0, 0), [0.5, 0.5], TIMES)
    rng = np.random.default_rng(13)
    X = sample_trajectories(m, (0, 0), [0.5, 0.5], TIMES, 20000, rng, initial_radius=0.1)
    share = occ.contains(X[:, -1], TIMES[-1]).mean()
    assert 0.92 <= share <= 0.99


def test_far_from_the_origin_is_the_same_prediction_translated():
    m = RationalIrrationalHuman(sigma=0.4, speed=0.6, nominal_heading=1.0)
    pred = BayesPredictor(m)
    near = pred.predict((0, 0), [0.7, 0.3], TIMES)
    far = pred.predict((1000.0, -500.0), [0.7, 0.3], TIMES)
    np.testing.assert_allclose(far.areas(), near.areas(), rtol=1e-6)
    c_near = np.array(near.sets[-1].centroid.coords[0])
    c_far = np.array(far.sets[-1].centroid.coords[0])
    np.testing.assert_allclose(c_far - c_near, [1000.0, -500.0], atol=1e-6)


def test_user_grid_and_point_mass():
    grid = Grid((-1.5, -1.5), (2.5, 1.5), (161, 121))
    pred = BayesPredictor(PAPER, grid=grid, initial_radius=0.0)
    g, probs, _ = pred.distribution((0, 0), [0.5, 0.5], TIMES)
    assert g is grid
    assert probs[0].max() == pytest.approx(1.0)  # the person sits on a grid point
    np.testing.assert_allclose(probs.sum(axis=(1, 2)), 1.0, atol=1e-12)
    with pytest.raises(GridError):
        pred.predict((5.0, 0.0), [0.5, 0.5], TIMES)
    small = BayesPredictor(PAPER, grid=Grid((-0.3, -0.3), (0.3, 0.3), (13, 13)))
    with pytest.warns(UserWarning, match="left the grid"):
        small.distribution((0, 0), [0.5, 0.5], TIMES)


def test_mass_threshold():
    p = np.array([[0.5, 0.2], [0.2, 0.1]])
    assert mass_threshold(p, 0.5) == 0.5
    assert mass_threshold(p, 0.6) == 0.2
    assert mass_threshold(p, 0.9) == 0.2
    assert mass_threshold(p, 0.95) == 0.1
    assert mass_threshold(np.array([0.3, 0.3]), 0.95) == 0.3  # lost mass: the whole support


def test_bad_input():
    pred = BayesPredictor(PAPER)
    with pytest.raises(ModelError, match="sum to one"):
        pred.predict((0, 0), [0.5, 0.6], TIMES)
    with pytest.raises(ModelError):
        pred.predict((np.nan, 0), [0.5, 0.5], TIMES)
    with pytest.raises(ModelError):
        pred.predict((0, 0), [0.5, 0.5], [0.0, 0.0])
    for mass in (0.0, 1.0, -0.1, 1.5, np.nan):
        with pytest.raises(ModelError):
            BayesPredictor(PAPER, mass=mass)
    with pytest.raises(ModelError):
        BayesPredictor(PAPER, dt=0)
    with pytest.raises(ReachError):
        BayesPredictor("not a model")
    with pytest.raises(GridError):
        BayesPredictor(PAPER, grid=Grid((0, 0, 0), (1, 1, 1), (5, 5, 5)))
