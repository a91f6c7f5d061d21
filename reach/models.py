"""The older import path of the people models, `reach.models.<name>`, kept working.

The heading policies P(u | x; λ) of a walking person live in their own modules: the interface
`reach.human_model.HumanModel`, the models `reach.goal_directed_human.GoalDirectedHuman` and
`reach.rational_irrational_human.RationalIrrationalHuman`, the wrapped normal density in `reach.wrapped_normal`,
angle wrapping in `reach.angles` and the input checks in `reach.model_inputs`. The public names are also
importable from `reach` itself.
"""
from .angles import TWO_PI, UNIFORM_DENSITY, wrap_angle
from .goal_directed_human import GoalDirectedHuman
from .human_model import AT_GOAL_TOLERANCE, HumanModel
from .model_inputs import as_headings, as_positions
from .rational_irrational_human import RationalIrrationalHuman
from .wrapped_normal import (
    wrapped_normal_curvature_bound,
    wrapped_normal_pdf,
    wraps_needed,
)

__all__ = [
    "AT_GOAL_TOLERANCE",
    "TWO_PI",
    "UNIFORM_DENSITY",
    "GoalDirectedHuman",
    "HumanModel",
    "RationalIrrationalHuman",
    "as_headings",
    "as_positions",
    "wrap_angle",
    "wrapped_normal_curvature_bound",
    "wrapped_normal_pdf",
    "wraps_needed",
]
