"""Planners: each implements `safeplan.plan.Planner`: `plan(state, goal, obstacles, humans, t0) -> Plan`."""
from .nlp import NLPPlanner
from .spline import SplinePlanner

__all__ = ["NLPPlanner", "SplinePlanner"]
