"""Beliefs: Bayes' rule by hand, the belief ODE against its closed form and an independent integrator."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from reach import (BeliefTracker, GoalDirectedHuman, MixingToward, ModelError, RationalIrrationalHuman, bayes_update,
                   belief_flow, belief_rate, observation_flow, posterior_table, validate_belief)

PAPER = GoalDirectedHuman([(2, 2), (2, -2)], speed=0.6, sigma=math.pi / 4)
RATIONAL = RationalIrrationalHuman(sigma=0.1, speed=0.6, nominal_heading=0.0)


def gauss(d, sigma, wraps=3):
    return sum(math.exp(-(d + 2 * math.pi * k) ** 2 / (2 * sigma ** 2)) for k in range(-wraps, wraps + 1)) / (
        math.sqrt(2 * math.pi) * sigma)


def logit(p):
    return math.log(p / (1 - p))


def closed_form_time(p0, p1, r, gamma=1.0):
    """T(p0 -> p1) for p' = gamma p (1 - p) (r - 1) / (1 + (r - 1) p) (the closed form of docs/guide/analysis.md)."""
    return ((logit(p1) - logit(p0)) / (r - 1) + math.log((1 - p0) / (1 - p1))) / gamma


def test_bayes_update_by_hand():
    s = math.pi / 4
    u = 0.3
    l1, l2 = gauss(u - math.pi / 4, s), gauss(u + math.pi / 4, s)
    p = 0.7
    expected = np.array([l1 * p, l2 * (1 - p)]) / (l1 * p + l2 * (1 - p))
    np.testing.assert_allclose(bayes_update(PAPER, [p, 1 - p], u, (0, 0)), expected, rtol=1e-12)
    # a heading toward goal 1 raises P(goal 1)
    assert bayes_update(PAPER, [0.5, 0.5], math.pi / 4, (0, 0))[0] > 0.5


def test_bayes_update_vectorised_pairs():
    rng = np.random.default_rng(0)
    n = 50
    u = rng.uniform(-math.pi, math.pi, n)
    pos = rng.uniform(-3, 3, (n, 2))
    p = rng.uniform(0, 1, n)
    b = np.stack([p, 1 - p], 1)
    out = bayes_update(PAPER, b, u, pos)
    assert out.shape == (n, 2)
    for i in range(n):
        np.testing.assert_allclose(out[i], bayes_update(PAPER, b[i], u[i], pos[i]), rtol=1e-13)
    table = posterior_table(PAPER, b, u, pos)
    np.testing.assert_allclose(table[np.arange(n), np.arange(n)], out, rtol=1e-13)
    # a shared belief broadcasts
    np.testing.assert_allclose(bayes_update(PAPER, [0.5, 0.5], u, pos)[3], bayes_update(PAPER, [0.5, 0.5], u[3], pos[3]))


def test_belief_rate():
    b = np.array([0.3, 0.7])
    post = bayes_update(PAPER, b, 0.2, (0.1, 0.1))
    np.testing.assert_allclose(belief_rate(PAPER, b, 0.2, (0.1, 0.1), gamma=2.0), 2.0 * (post - b), rtol=1e-13)
    mix = MixingToward([0.5, 0.5], rate=0.4)
    np.testing.assert_allclose(belief_rate(PAPER, b, 0.2, (0.1, 0.1), gamma=1.0, intrinsic=mix),
                               post - b + 0.4 * (np.array([0.5, 0.5]) - b), rtol=1e-13)
    assert abs(belief_rate(PAPER, b, 0.2, (0.1, 0.1)).sum()) < 1e-15


@pytest.mark.parametrize("u", [0.0, 0.1, 0.2, 0.25])
@pytest.mark.parametrize("gamma", [1.0, 2.5])
def test_belief_ode_against_closed_form(u, gamma):
    """Position-independent policy: T(p0 -> p1) from the closed form; the integrated belief must land on p1."""
    l0, l1 = gauss(u, 0.1), 1 / (2 * math.pi)
    r = l0 / l1
    p0 = 0.1
    p1 = 0.9 if r > 1 else 0.02
    T = closed_form_time(p0, p1, r, gamma)
    assert T > 0
    b = belief_flow(RATIONAL, [p0, 1 - p0], u, (0, 0), T, gamma=gamma)
    assert b[0] == pytest.approx(p1, abs=1e-10)
    tracker = BeliefTracker(RATIONAL, [p0, 1 - p0], gamma=gamma)
    for _ in range(37):
        tracker.observe((3.0, -1.0), u, T / 37)
    assert tracker.belief[0] == pytest.approx(p1, abs=1e-10)


def test_paper_t_min_closed_form():
    """u = 0 from (0.1, 0.9): the closed form gives 3.2 s (the paper's t_min) for a target of about 0.955."""
    r = gauss(0.0, 0.1) / (1 / (2 * math.pi))
    assert closed_form_time(0.1, 0.955, r) == pytest.approx(3.2, abs=0.05)
    b = belief_flow(RATIONAL, [0.1, 0.9], 0.0, (0, 0), closed_form_time(0.1, 0.955, r))
    assert b[0] == pytest.approx(0.955, abs=1e-10)


def test_belief_flow_against_independent_integrator_three_hypotheses():
    model = GoalDirectedHuman([(3, 0), (0, 3), (-3, -3)], 0.6, [0.4, 0.8, 1.2])
    pos, u, gamma = np.array([0.2, -0.1]), 0.4, 1.7
    lik = model.likelihood_at([u], pos[None])[0]

    def rhs(_, p):
        post = lik * p / np.dot(lik, p)
        return gamma * (post - p)

    p0 = np.array([0.2, 0.5, 0.3])
    for T in [0.05, 0.7, 3.0]:
        ref = solve_ivp(rhs, (0, T), p0, rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]
        np.testing.assert_allclose(belief_flow(model, p0, u, pos, T, gamma=gamma), ref, atol=1e-10)


def test_belief_flow_with_mixing_against_independent_integrator():
    pos, u, gamma = np.array([0.0, 0.0]), 0.5, 1.0
    lik = PAPER.likelihood_at([u], pos[None])[0]
    ref_belief, rate = np.array([0.5, 0.5]), 0.8
    mix = MixingToward(ref_belief, rate)

    def rhs(_, p):
        return gamma * (lik * p / np.dot(lik, p) - p) + rate * (ref_belief - p)

    p0 = np.array([0.1, 0.9])
    T = 2.0
    ref = solve_ivp(rhs, (0, T), p0, rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]
    np.testing.assert_allclose(belief_flow(PAPER, p0, u, pos, T, gamma=gamma, intrinsic=mix), ref, atol=1e-6)


def test_observation_flow_edge_cases():
    p = np.array([[0.3, 0.7], [1.0, 0.0], [0.5, 0.5], [0.4, 0.6]])
    lik = np.array([[2.0, 0.5], [0.1, 3.0], [0.0, 0.0], [1.0, 1.0]])
    out = observation_flow(p, lik, 0.5)
    np.testing.assert_allclose(out.sum(axis=1), 1.0)
    np.testing.assert_allclose(out[1], [1.0, 0.0])  # a zero belief stays zero
    np.testing.assert_allclose(out[2], [0.5, 0.5])  # no information: unchanged
    np.testing.assert_allclose(out[3], [0.4, 0.6])  # equal likelihoods: unchanged
    assert out[0, 0] > 0.3
    np.testing.assert_allclose(observation_flow(p, lik, 0.0), p)
    # a huge likelihood ratio: the belief approaches P+ = 1 like 1 - (1 - p0) exp(-gamma t)
    big = observation_flow(np.array([[1e-6, 1 - 1e-6]]), np.array([[1e6, 1e-6]]), 5.0)
    assert big[0, 0] == pytest.approx(1 - (1 - 1e-6) * math.exp(-5.0), rel=1e-6)


def test_tracker_bayes_mode_and_tracks():
    tracker = BeliefTracker(PAPER, [0.5, 0.5], mode="bayes")
    b = np.array([0.5, 0.5])
    for u, x in [(0.5, (0, 0)), (0.7, (0.1, 0.05)), (-0.2, (0.2, 0.1))]:
        b = bayes_update(PAPER, b, u, x)
        tracker.observe(x, u, 0.1)
    np.testing.assert_allclose(tracker.belief, b)
    # a recorded track walking toward goal 1 raises its probability; standing still carries no heading
    track = np.array([[0, 0], [0.05, 0.05], [0.1, 0.1], [0.1, 0.1], [0.15, 0.15]])
    tr = BeliefTracker(PAPER, [0.5, 0.5])
    beliefs = tr.observe_track(track, np.arange(5) * 0.1)
    assert beliefs.shape == (5, 2)
    assert np.all(np.diff(beliefs[:, 0])[[0, 1, 3]] > 0) and np.diff(beliefs[:, 0])[2] == 0
    expected = belief_flow(PAPER, beliefs[1], math.pi / 4, (0.05, 0.05), 0.1)
    np.testing.assert_allclose(beliefs[2], expected)


def test_validate_belief():
    np.testing.assert_allclose(validate_belief([0.25, 0.75], 2), [0.25, 0.75])
    np.testing.assert_allclose(validate_belief([0.5, 0.5 + 5e-7], 2).sum(), 1.0)
    for bad, match in [([0.5, 0.6], "sum to one"), ([1.2, -0.2], "negative"), ([0.5, 0.5, 0.0], "2 entries"),
                       ([np.nan, 1.0], "not finite"), (0.5, "2 entries")]:
        with pytest.raises(ModelError, match=match):
            validate_belief(bad, 2)
    with pytest.raises(ModelError, match=r"\[0.5, 0.6\]"):
        bayes_update(PAPER, [0.5, 0.6], 0.0, (0, 0))


def test_bad_inputs():
    with pytest.raises(ModelError):
        belief_rate(PAPER, [0.5, 0.5], 0.0, (0, 0), gamma=-1)
    with pytest.raises(ModelError):
        belief_flow(PAPER, [0.5, 0.5], 0.0, (0, 0), dt=-0.1)
    with pytest.raises(ModelError):
        bayes_update(PAPER, [0.5, 0.5], 0.0, (np.nan, 0))
    with pytest.raises(ModelError):
        MixingToward([0.5, 0.6], 1.0)
    with pytest.raises(ModelError):
        MixingToward([0.5, 0.5], -1.0)
    with pytest.raises(ModelError):
        BeliefTracker(PAPER, [0.5, 0.5], mode="magic")
    with pytest.raises(ModelError):
        belief_flow(PAPER, [0.5, 0.5], 0.0, (0, 0), 0.1, intrinsic=MixingToward([0.2, 0.3, 0.5], 1.0))


@pytest.mark.parametrize("belief, words", [
    ("abc", "must be 2 probabilities"),
    ([[0.5, 0.5]], r"must be one vector of 2 probabilities.*shape \(1, 2\)"),
    (0.5, r"must be one vector of 2 probabilities.*shape \(\)"),
    ([0.2, 0.3, 0.5], "must have 2 entries"),
    ([0.7, 0.7], "does not sum to one"),
    ([1.5, -0.5], "negative entries"),
])
def test_one_belief_vector_is_checked(belief, words):
    from reach.beliefs import validate_belief_vector
    with pytest.raises(ModelError, match=words):
        validate_belief_vector(belief, 2)


def test_one_belief_vector_is_renormalised():
    from reach.beliefs import validate_belief_vector
    b = validate_belief_vector([0.3, 0.7 + 5e-7], 2)
    assert b.shape == (2,) and b.sum() == 1.0 and b[0] == pytest.approx(0.3, abs=1e-6)
