"""The paper's section IV facts that compare the three predictors (BA-FRS, Bayesian, full FRS)."""
import numpy as np
import pytest

import reach
from reach.goal_directed_human import GoalDirectedHuman

TIMES = np.linspace(0.0, 1.5, 16)


@pytest.fixture(scope="module")
def human():
    return GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)


@pytest.mark.parametrize("prior", [0.5, 0.9])
def test_bafrs_at_small_delta_contains_bayes_set(human, prior):
    """With a correct prior, the BA-FRS at a small δ holds the Bayesian 95 % set at every time.

    Both within the exact full FRS (the disk r0 + v t, to which the BA-FRS is clipped): the Bayesian grid's
    numerical spread puts a little mass beyond it, where no person starting in the initial disk can be.
    """
    belief = (prior, 1 - prior)
    ba = reach.BAFRSPredictor(human, delta=0.05).predict((0.0, 0.0), belief, TIMES)
    by = reach.clip_to_reach(reach.BayesPredictor(human, mass=0.95, initial_radius=0.1).predict(
        (0.0, 0.0), belief, TIMES), (0.0, 0.0), 0.1, human.speed)
    for k in range(1, len(TIMES)):
        b = by.sets[k]
        assert b.difference(ba.sets[k]).area <= 1e-3 * max(b.area, 1e-9), f"t = {TIMES[k]}"


def test_bafrs_is_robust_to_the_prior(human):
    """Changing the prior from 0.5 to 0.9 moves the BA-FRS much less than the Bayesian set (normalised
    symmetric difference at T)."""
    def change(make):
        a = make().predict((0.0, 0.0), (0.5, 0.5), TIMES).sets[-1]
        b = make().predict((0.0, 0.0), (0.9, 0.1), TIMES).sets[-1]
        return a.symmetric_difference(b).area / a.union(b).area

    ba = change(lambda: reach.BAFRSPredictor(human, delta=0.1))
    by = change(lambda: reach.BayesPredictor(human, mass=0.95))
    assert ba < 0.5 * by, (ba, by)


def test_misspecified_goal_bayes_misses_the_walk(human):
    """The paper's misspecified goal: a person walking straight along +x (true goal (2, 0)) from the origin.

    The BA-FRS (δ = 0.2, prior 0.5) holds every position of the walk; the Bayesian 95 % set misses most of it.
    """
    walk = np.stack([0.6 * TIMES, np.zeros_like(TIMES)], 1)
    ba = reach.BAFRSPredictor(human, delta=0.2).predict((0.0, 0.0), (0.5, 0.5), TIMES)
    by = reach.BayesPredictor(human, mass=0.95).predict((0.0, 0.0), (0.5, 0.5), TIMES)
    ba_cov = np.mean([ba.contains(walk[k:k + 1], t)[0] for k, t in enumerate(TIMES)])
    late = TIMES >= 0.5
    by_cov = np.mean([by.contains(walk[k:k + 1], t)[0] for k, t in enumerate(TIMES) if t >= 0.5])
    assert ba_cov == 1.0
    assert by_cov < 0.5, f"the Bayesian set covered {by_cov:.2f} of the walk after 0.5 s"
    assert late.sum() > 5
