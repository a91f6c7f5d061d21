"""Planners: every one implements `safeplan.plan.Planner` (`plan(state, goal, obstacles, humans, t0) -> Plan`)."""
from .nlp import NLPPlanner

__all__ = ["NLPPlanner"]
