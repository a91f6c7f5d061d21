"""A `reach.CachedBAFRSPredictor` seen at one fixed nominal heading, as `reach.OnlinePredictor` uses it."""
from __future__ import annotations

import math

from .errors import ModelError
from .occupancy import Occupancy
from .predictor import Predictor
from .rational_irrational_human import RationalIrrationalHuman


class HeadingView(Predictor):
    """A `CachedBAFRSPredictor` at a fixed nominal heading (rad): `predict(position, belief, times)`.

    What `reach.OnlinePredictor` rebuilds for every newly observed heading of an observed-heading model; it
    costs nothing, since the sets come from the shared table.
    """

    kind = "bafrs"

    def __init__(self, cached, heading: float):
        heading = float(heading)
        if not math.isfinite(heading):
            raise ModelError(f"heading must be a finite angle (rad), got {heading!r}")
        self.cached, self.heading = cached, heading
        h = cached.human
        self.human = RationalIrrationalHuman(sigma=h.sigma, speed=h.speed, nominal_heading=heading,
                                             min_speed=h.min_speed if h.min_speed < h.speed else None)

    @property
    def last_timing(self) -> dict:
        """The shared predictor's timings of its last prediction (s)."""
        return self.cached.last_timing

    def predict(self, position, belief, times) -> Occupancy:
        """`CachedBAFRSPredictor.predict` at this view's heading (same parameters, units and guarantee)."""
        return self.cached.predict(position, belief, times, heading=self.heading)

    def __repr__(self):
        return f"{self.cached!r}.with_heading({self.heading:.4g})"
