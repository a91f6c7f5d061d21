"""Regenerate the paper's prediction figures as PNG files (figures 1-3 of Bansal et al., ICRA 2020).

    python examples/paper_figures.py [--out figures]

- front.png: full FRS, BA-FRS (δ = 0.2) and Bayesian 95 % set at T = 1.5 s, prior (0.5, 0.5);
- prior_delta_grid.png: priors {0.5, 0.9} x δ {0.05, 0.1, 0.2} at T = 1.5 s;
- bafrs_3d.png: the joint (x, y, P(g1)) BA-FRS and its projections over 3 s (prior 0.8, δ = 0.3).
The person starts at the origin, goals (2, 2) and (2, -2), sigma pi/4, speed 0.6 m/s, r0 0.2 m as in the paper.
Every set is drawn within the exact full FRS, the disk r0 + v t around the person (`reach.clip_to_reach`): the
HJ predictors clip to it by default and the Bayesian sets are clipped here, so no set sticks out of the full FRS
by a grid margin or by the Bayesian grid's numerical spread.
"""
import argparse
import os

import numpy as np

import reach
from reach import plots

GOALS = [(2.0, 2.0), (2.0, -2.0)]


class ClippedBayes:
    """A `reach.BayesPredictor` whose sets are intersected with the exact full FRS of its own start: the disk
    initial_radius + v t."""

    def __init__(self, human, mass=0.95):
        self.inner = reach.BayesPredictor(human, mass=mass)
        self.r0, self.speed = float(self.inner.initial_radius), float(human.speed)

    def predict(self, position, belief, times):
        occ = self.inner.predict(position, belief, times)
        return reach.clip_to_reach(occ, position, self.r0, self.speed)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="figures", help="folder for the PNG files (created if missing)")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    human = reach.GoalDirectedHuman(goals=GOALS, speed=0.6, sigma=np.pi / 4)
    times = np.linspace(0.0, 1.5, 16)
    r0 = 0.2
    frs = reach.FullFRSPredictor(speed=0.6, r0=r0).predict((0.0, 0.0), None, times)
    bafrs = reach.BAFRSPredictor(human, delta=0.2, r0=r0).predict((0.0, 0.0), (0.5, 0.5), times)
    bayes = ClippedBayes(human).predict((0.0, 0.0), (0.5, 0.5), times)
    plots.plot_comparison({"frs": frs, "bafrs": bafrs, "bayes": bayes}, 1.5, goals=GOALS,
                          extent=(-1.5, 2.5, -2.0, 2.0), path=os.path.join(args.out, "front.png"))
    plots.plot_prior_delta_grid(lambda d: reach.BAFRSPredictor(human, delta=d, r0=r0),
                                lambda: ClippedBayes(human), frs, times=times, goals=GOALS,
                                path=os.path.join(args.out, "prior_delta_grid.png"))
    pred = reach.BAFRSPredictor(human, delta=0.3, r0=r0)
    sol = pred.solve((0.0, 0.0), (0.8, 0.2), np.linspace(0.0, 3.0, 7))
    plots.plot_bafrs_3d(sol, path=os.path.join(args.out, "bafrs_3d.png"))
    print(f"wrote front.png, prior_delta_grid.png and bafrs_3d.png to {args.out}/")


if __name__ == "__main__":
    main()
