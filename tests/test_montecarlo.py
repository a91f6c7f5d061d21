"""Monte-Carlo samplers: the model's own paths, and paths that are δ-likely at every instant."""
import math

import numpy as np
import pytest

from reach import (GoalDirectedHuman, ModelError, RationalIrrationalHuman, observation_flow,
                   sample_delta_likely_paths, sample_trajectories)

PAPER = GoalDirectedHuman([(2, 2), (2, -2)], speed=0.6, sigma=math.pi / 4)
TIMES = np.linspace(0.0, 1.5, 16)


def test_trajectories_shape_speed_and_lambda_draws():
    rng = np.random.default_rng(0)
    X, lam = sample_trajectories(PAPER, (1.0, -1.0), [0.7, 0.3], TIMES + 10.0, 4000, rng, return_lambdas=True)
    assert X.shape == (4000, 16, 2)
    np.testing.assert_allclose(X[:, 0], np.tile([1.0, -1.0], (4000, 1)))
    steps = np.linalg.norm(np.diff(X, axis=1), axis=2)
    np.testing.assert_allclose(steps, 0.06, rtol=1e-12)  # a heading held for each 0.1 s at 0.6 m/s
    assert np.mean(lam == 0) == pytest.approx(0.7, abs=0.03)
    # paths of goal 1 go up, paths of goal 2 go down
    assert X[lam == 0, -1, 1].mean() > -0.5 and X[lam == 1, -1, 1].mean() < -1.3


def test_trajectories_mean_against_closed_form():
    """Fixed heading density around 0: E[x(T)] = v T exp(-sigma^2/2), E[y(T)] = 0."""
    m = RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=0.0)
    rng = np.random.default_rng(1)
    X = sample_trajectories(m, (0, 0), 0, [0.0, 1.0, 2.05], 20000, rng, heading_resample_dt=0.1)
    end = X[:, -1]
    assert end[:, 0].mean() == pytest.approx(2.05 * math.exp(-0.045), abs=0.003)
    assert abs(end[:, 1].mean()) < 0.01
    # 21 draws of 0.1 s minus a partial last one: Var(y) = sum of (v dt)^2 Var(sin u)
    var_sin = 0.5 * (1 - math.exp(-2 * 0.09))
    expected = (20 * 0.1 ** 2 + 0.05 ** 2) * var_sin
    assert end[:, 1].var() == pytest.approx(expected, rel=0.05)


def test_initial_disk():
    rng = np.random.default_rng(2)
    X = sample_trajectories(PAPER, (0, 0), [0.5, 0.5], [0.0], 20000, rng, initial_radius=0.2)
    r2 = np.sum(X[:, 0] ** 2, axis=1)
    assert r2.max() <= 0.04 + 1e-12 and r2.mean() == pytest.approx(0.02, rel=0.03)


def _check_delta_likely(model, Y, B, times, delta, gamma):
    """Headings held between outputs (substep = output spacing): each is δ-likely, and beliefs follow the ODE."""
    n, T, K = B.shape
    dt = np.diff(times)
    for k in range(T - 1):
        d = Y[:, k + 1] - Y[:, k]
        step = np.linalg.norm(d, axis=1)
        moving = step > 0
        np.testing.assert_allclose(step[moving], model.speed * dt[k], rtol=1e-9)
        u = np.arctan2(d[:, 1], d[:, 0])
        lik = model.likelihood_at(u, Y[:, k])
        density = np.sum(lik * B[:, k], axis=1)
        assert np.all(density[moving] >= delta * (1 - 1e-9)), "a heading below δ"
        np.testing.assert_allclose(B[moving, k + 1], observation_flow(B[moving, k], lik[moving], gamma * dt[k]),
                                   atol=1e-10)


@pytest.mark.parametrize("model, prior, delta", [
    (PAPER, [0.9, 0.1], 0.2),
    (PAPER, [0.5, 0.5], 0.05),
    (GoalDirectedHuman([(2, 2), (2, -2), (-1, 3)], 0.6, [math.pi / 4, 0.5, 0.8]), [0.2, 0.5, 0.3], 0.15),
    (RationalIrrationalHuman(0.1, 0.6), [0.1, 0.9], 0.3),
])
def test_delta_likely_paths_are_delta_likely(model, prior, delta):
    rng = np.random.default_rng(3)
    times = np.linspace(0, 1.5, 31)  # substep = 0.05 s = the output spacing: the heading is visible
    Y, B = sample_delta_likely_paths(model, (0, 0), prior, times, delta, gamma=1.3, n=300, rng=rng, substep=0.05)
    assert Y.shape == (300, 31, 2) and B.shape == (300, 31, len(prior))
    np.testing.assert_allclose(B.sum(axis=2), 1.0, atol=1e-12)
    _check_delta_likely(model, Y, B, times, delta, 1.3)


def test_delta_likely_paths_explore_the_extremes():
    rng = np.random.default_rng(4)
    Y, B, info = sample_delta_likely_paths(PAPER, (0, 0), [0.5, 0.5], TIMES, 0.2, n=600, rng=rng, return_info=True)
    kinds = info["strategy"]
    assert info["valid"].all() and info["worst_end_ratio"] >= 1.0
    end = Y[:, -1]
    radius = np.linalg.norm(end, axis=1)
    assert radius.max() >= 0.99 * 0.9  # straight-line walkers reach v T
    angles = np.arctan2(end[:, 1], end[:, 0])
    assert angles.max() > 1.0 and angles.min() < -1.0  # beyond both goal directions (arc edges)
    assert np.any((np.abs(angles) < 0.05) & (radius > 0.85))  # the misspecified walk straight along +x
    assert set(kinds) == {"uniform", "switching", "edge", "goal", "constant"}
    # beliefs move both ways from the prior
    assert B[:, -1, 0].max() > 0.7 and B[:, -1, 0].min() < 0.3


def test_delta_likely_constant_heading_along_x_is_allowed_for_paper_case():
    """The misspecified-goal walk: heading 0 stays δ-likely for 1.5 s from prior (0.5, 0.5), δ = 0.2."""
    rng = np.random.default_rng(5)
    Y, B = sample_delta_likely_paths(PAPER, (0, 0), [0.5, 0.5], TIMES, 0.2, n=200, rng=rng,
                                     strategies={"goal": 1.0})
    # goal walkers head for (2, 2) or (2, -2); none stalls
    assert np.all(np.linalg.norm(Y[:, -1], axis=1) > 0.85)


def test_bad_inputs():
    rng = np.random.default_rng(0)
    with pytest.raises(ModelError, match="no heading"):
        sample_delta_likely_paths(PAPER, (0, 0), [0.5, 0.5], TIMES, 0.6, n=10, rng=rng)
    with pytest.raises(ModelError):
        sample_delta_likely_paths(PAPER, (0, 0), [0.5, 0.5], TIMES, -0.1, n=10, rng=rng)
    with pytest.raises(ModelError):
        sample_delta_likely_paths(PAPER, (0, 0), [0.5, 0.5], TIMES, 0.1, n=10, rng=rng, strategies={"fly": 1})
    with pytest.raises(ModelError):
        sample_delta_likely_paths(PAPER, (0, 0), [0.5, 0.6], TIMES, 0.1, n=10, rng=rng)
    with pytest.raises(ModelError):
        sample_trajectories(PAPER, (np.nan, 0), [0.5, 0.5], TIMES, 10, rng)
    with pytest.raises(ModelError):
        sample_trajectories(PAPER, (0, 0), [0.5, 0.5], [0.0, 0.0], 10, rng)
    with pytest.raises(ModelError):
        sample_trajectories(PAPER, (0, 0), 3, TIMES, 10, rng)
    with pytest.raises(ModelError):
        sample_trajectories(PAPER, (0, 0), [0.5, 0.5], TIMES, 0, rng)


def test_delta_zero_paths_fill_the_full_frs_disk():
    """δ = 0 allows every heading: the end points reach v T in every direction and never beyond."""
    rng = np.random.default_rng(6)
    Y, _ = sample_delta_likely_paths(PAPER, (1.0, 1.0), [0.9, 0.1], TIMES, 0.0, n=800, rng=rng)
    rel = Y[:, -1] - np.array([1.0, 1.0])
    radius = np.linalg.norm(rel, axis=1)
    assert radius.max() <= 0.9 + 1e-9
    angles = np.arctan2(rel[:, 1], rel[:, 0])
    far = radius > 0.85
    hist, _ = np.histogram(angles[far], bins=8, range=(-math.pi, math.pi))
    assert np.all(hist > 0)
