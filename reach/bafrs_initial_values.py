"""The initial values of a BA-FRS prediction (`BAFRSInitialValues`, a base class of `reach.BAFRSPredictor`):
the initial disk around the measured position times the belief box around the current belief, capped at
`VALUE_CAP_CELLS` (x, y) cells."""
from __future__ import annotations

import numpy as np

from .grid import Grid

#: The initial values' cap, in (x, y) cells (`BAFRSPredictor.value_cap`). Uncapped, a fine belief axis (161 cells
#: at 0.2 m: values to 25 m) left jumps of several metres at the band's ends, and on the belief-resolution study's
#: reference (two goals, tube mode, prior 0.9) the band's corner next to a goal became unstable: the set jumped 12
#: cells outside the exact reach disk at 1 s. 16 and 32 cells remove it, 64 does not; at 32 the cap binds at no node
#: of the shipped scenarios' and recorded windows' settings (16 bound at up to a third of them and moved their sets
#: by up to 0.09 cells). docs/guide/bafrs_numerics.md, tests/test_bafrs_value_cap.py.
VALUE_CAP_CELLS = 32


class BAFRSInitialValues:
    """The initial values of a BA-FRS prediction (a base class of `reach.BAFRSPredictor`).

    It relies on the predictor's attributes: `K` (number of hypotheses), `r0` (initial radius, m),
    `belief_halfwidth` (half-width of the belief box, probability) and `belief_scale` (m per unit of
    probability, or None).
    """

    def initial_values(self, grid: Grid, position, belief, box_spacing: float | None = None) -> np.ndarray:
        """The initial values of a prediction: negative inside the initial set.

        Parameters
        ----------
        grid : Grid
            The prediction's grid (from `grid_for`).
        position : array_like, shape (2,)
            Measured position, m.
        belief : numpy.ndarray, shape (K,)
            Current belief over the hypotheses.
        box_spacing : float, optional
            The belief spacing by which the belief box is grown (default: the grid's); the halved solve of the
            belief estimate starts from the box of the prediction's grid.

        Returns
        -------
        numpy.ndarray
            Array of the grid's shape: max(signed distance to the disk of radius r0 (m), signed distance to the
            belief box scaled by `belief_scale`), at most `value_cap` (m).
        """
        disk = grid.ball(position, self.r0, dims=(0, 1))
        if self.K == 1:
            return disk
        scale = self.belief_scale
        if scale is None:
            scale = float(min(grid.spacing[:2]) / grid.spacing[2])
        # the belief box [b - w, b + w] (within [0, 1]) grown by half a belief cell on each side, at least two
        # cells wide: every node of the box is then at least half a cell inside. An edge on a node (a belief at an
        # axis end, or w a multiple of the spacing) leaves a set of zero thickness along the belief axis that the
        # dissipation erodes: with belief (0, 1) and 5 or 11 belief cells the set grew at 0.9 of the person's speed.
        # A larger initial set only adds reachable states (monotonicity), so the set stays an over-approximation.
        sp = grid.spacing[2] if box_spacing is None else float(box_spacing)
        lo = np.clip(belief[:-1] - self.belief_halfwidth, 0.0, 1.0) - 0.5 * sp
        hi = np.clip(belief[:-1] + self.belief_halfwidth, 0.0, 1.0) + 0.5 * sp
        hi = np.maximum(hi, lo + 2.0 * sp)
        box = grid.box(lo, hi, dims=tuple(range(2, grid.ndim))) * scale
        return np.minimum(np.maximum(disk, box), self.value_cap(grid))

    def value_cap(self, grid: Grid) -> float:
        """The largest initial value, m: `VALUE_CAP_CELLS` (x, y) cells of `grid`.

        The belief box's term of the initial values grows by one (x, y) cell per belief cell, to tens of metres
        along a fine belief axis (25 m at 161 belief cells and 0.2 m). The cap bounds the jumps that the stencils
        at the narrow band's ends then read (see `VALUE_CAP_CELLS`); it changes no value near the front, and
        min(V, c) with c > 0 has the same zero level set, which evolves the same way (the Hamiltonian is
        homogeneous of degree one in the gradient).

        Parameters
        ----------
        grid : Grid
            The prediction's grid.

        Returns
        -------
        float
            VALUE_CAP_CELLS x the largest (x, y) spacing of `grid`, m.
        """
        return float(VALUE_CAP_CELLS * max(grid.spacing[:2]))
