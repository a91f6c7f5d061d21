"""safeplan: a Dubins-car robot planning around people predicted by `reach`."""
from .errors import SafeplanError
from .plan import Plan, Planner, PlanStatus
from .planners import NLPPlanner, SplinePlanner
from .robot import DubinsCar

__all__ = ["SafeplanError", "DubinsCar", "Plan", "Planner", "PlanStatus", "NLPPlanner", "SplinePlanner"]

# the closed loop: scenarios, simulation, episodes, metrics
from .scenario import Scenario, ScenarioError, list_scenarios, load_scenario
from .simulate import simulate
from .episode import Episode
from .metrics import compute_metrics, coverage, conservativeness

__all__ += ["Scenario", "ScenarioError", "load_scenario", "list_scenarios", "simulate", "Episode",
            "compute_metrics", "coverage", "conservativeness"]
