"""How a planner reads a person's predicted occupancy over its horizon.

Time beyond an occupancy's range: a plan may look further ahead than a prediction reaches. Before
`occ.t_start` the first set is used and after `occ.t_end` the last set is held (`set_at`; for a growing
prediction that is the largest set it produced; a planner cannot know more than that). Between output times
`Occupancy.at` gives the union of the two neighbouring sets. An occupancy truncated by its grid's edge
(`truncated_from` at or before the horizon's end, `truncated_predictions`) is never planned against.
"""
from __future__ import annotations

from shapely.geometry.base import BaseGeometry

from reach import Occupancy

from .problem import Problem


def truncated_predictions(problem: Problem, t_end: float) -> str:
    """Why the problem's occupancies cannot be planned against up to `t_end` (s): the people whose occupancy is
    truncated (`reach.Occupancy.truncated_from`) at or before t_end; "" when there are none."""
    cut = [f"human {i} (from t = {h.truncated_from:g} s)" for i, h in enumerate(problem.humans)
           if h.is_truncated_by(t_end)]
    if not cut:
        return ""
    return ("the predicted occupancy of " + ", ".join(cut) + " is truncated by its grid's edge inside the horizon "
            f"ending at t = {t_end:g} s (the person may be outside it): no plan can be verified safe")


def set_at(occ: Occupancy, t: float) -> BaseGeometry:
    """The occupancy's set at time t (s), holding the first set before its range and the last set after it."""
    if t <= occ.t_start:
        return occ.sets[0]
    if t >= occ.t_end:
        return occ.sets[-1]
    return occ.at(t)
