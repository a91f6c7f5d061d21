"""The belief-resolution allowance of a BA-FRS prediction (`BAFRSBeliefMargins`, a base class of
`reach.BAFRSPredictor`): the outward buffer (m) of each set for the belief grid's resolution, from
`belief_margin`, the worst-model bound or a second solve at half the belief resolution."""
from __future__ import annotations

import numpy as np

from .belief_resolution import belief_allowance, halved_allowance, halved_belief_grid
from .errors import ModelError
from .grid import Grid
from .occupancy import Occupancy
from .reach_disk import clip_to_reach
from .solver import solve


class BAFRSBeliefMargins:
    """The belief allowance of a BA-FRS prediction (a base class of `reach.BAFRSPredictor`).

    It relies on the predictor's attributes: `K`, `human` (its `speed`, m/s), `gamma` (1/s), `intrinsic`,
    `margin`, `belief_margin` (m or None), `belief_lag_rate`, `belief_estimate`, `r0` (m), `settings`, and its
    `initial_values(grid, position, belief, box_spacing)` and `system_for(grid)`.
    """

    def belief_margins(self, grid: Grid, times, raw_sets=None, position=None, belief=None) -> np.ndarray:
        """The belief-resolution buffer (m) of each set of a prediction on `grid` at `times`.

        Parameters
        ----------
        grid : Grid
            The prediction's grid (its belief spacing is used).
        times : array_like, shape (T,)
            Absolute prediction times, s; times[0] is the time of the measurement.
        raw_sets : sequence of shapely geometries, optional
            The prediction's raw (margin 0) (x, y) sets, m, clipped to the exact reach disk, length T. The
            halved estimate needs them, with `position` and `belief`, and solves again at half the belief
            resolution.
        position : array_like, shape (2,), optional
            Measured position, m (halved estimate).
        belief : numpy.ndarray, shape (K,), optional
            Current belief (halved estimate).

        Returns
        -------
        numpy.ndarray, shape (T,)
            Zero at times[0]; then `belief_margin` when it was given, else zero when `margin` was given or the
            belief does not move (γ and the intrinsic rate 0), else the allowance of `belief_estimate` (zero
            for K = 1).

        Raises
        ------
        ModelError
            When the halved estimate is asked for without `raw_sets`, `position` and `belief`.
        """
        t = np.asarray(times, dtype=float)
        if self.K == 1:
            return np.zeros(len(t))
        if self.belief_margin is not None:
            return np.where(t > t[0], self.belief_margin, 0.0)
        moving = self.gamma + (0.0 if self.intrinsic is None else float(self.intrinsic.mixing_rate))
        if self.margin is not None or moving <= 0:
            return np.zeros(len(t))
        bound = belief_allowance(float(self.human.speed), t - t[0], float(max(grid.spacing[2:])), moving,
                                 self.belief_lag_rate)
        halved = halved_belief_grid(grid) if self.belief_estimate != "bound" else None
        if halved is None:
            return bound
        if raw_sets is None or position is None or belief is None:
            raise ModelError("the halved belief estimate needs the prediction's raw sets, position and belief")
        coarse_grid, ratio = halved
        start = self.initial_values(coarse_grid, position, belief, box_spacing=grid.spacing[2])
        sol = solve(self.system_for(coarse_grid), coarse_grid, start, t - t[0], self.settings, outputs="projection")
        coarse = clip_to_reach(Occupancy.from_values(coarse_grid, t, sol.projection(), dims=(0, 1)), position, self.r0,
                               float(self.human.speed))
        estimate = halved_allowance(raw_sets, coarse.sets, ratio, bound)
        return np.minimum(estimate, bound) if self.belief_estimate == "least" else estimate
