"""What every planner returns (`Plan`), the interface every planner follows (`Planner`), and what they share:
input validation, the exact shapely safety check of a trajectory, and the braking fallback.

This module gathers those names in one place; each idea lives in its own module:

- `safeplan.plan_result`: `Plan` and `PlanStatus`;
- `safeplan.problem`: the validated query (`Problem`, `make_problem`);
- `safeplan.predicted_sets`: how a planner reads an occupancy over its horizon (`set_at`,
  `truncated_predictions`);
- `safeplan.trajectory_check`: the exact check (`check_trajectory`, `SafetyReport`);
- `safeplan.start_checks`: the start and goal checks (`start_overlaps`, `overlapped_humans`,
  `overlaps_obstacle`, `goal_blocked`);
- `safeplan.plan_building`: checked plans from controls and the braking fallback (`build_plan`,
  `braking_controls`, `braking_plan`);
- `safeplan.planner_base`: the `Planner` base class and its `Attempt`s.

A plan is executable as it stands: `controls[k]` = (v, omega) is held over [times[k], times[k+1]], and
`states` is the exact rollout of those controls from the given state (`DubinsCar` arcs), so the exact
check verifies precisely what the robot will do when it executes the plan open loop.

Time beyond an occupancy's range: a plan may look further ahead than a prediction reaches. Before
`occ.t_start` the first set is used and after `occ.t_end` the last set is held (for a growing prediction
that is the largest set it produced; a planner cannot know more than that). Between output times
`Occupancy.at` gives the union of the two neighbouring sets. An occupancy truncated by its grid's edge
(`truncated_from` at or before the horizon's end) is never planned against: the plan is the braking plan with
status `unsafe_prediction`.
"""
from __future__ import annotations

from .plan_building import braking_controls, braking_plan, build_plan
from .plan_result import Plan, PlanStatus
from .planner_base import Attempt, Planner
from .predicted_sets import set_at, truncated_predictions
from .problem import Problem, _check_polygon, make_problem
from .start_checks import (
    goal_blocked,
    overlapped_humans,
    overlaps_obstacle,
    start_overlaps,
)
from .trajectory_check import SafetyReport, _signed_window_distance, check_trajectory

__all__ = ["Attempt", "Plan", "PlanStatus", "Planner", "Problem", "SafetyReport", "_check_polygon",
           "_signed_window_distance", "braking_controls", "braking_plan", "build_plan", "check_trajectory",
           "goal_blocked", "make_problem", "overlapped_humans", "overlaps_obstacle", "set_at", "start_overlaps",
           "truncated_predictions"]
