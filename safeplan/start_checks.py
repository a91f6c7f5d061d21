"""Checks of a planning query before any planning: whether the robot disk already overlaps a set at the start
(`start_overlaps`, `overlapped_humans`, `overlaps_obstacle`) and whether it can stand at the goal
(`goal_blocked`)."""
from __future__ import annotations

import shapely

from .predicted_sets import set_at
from .problem import Problem
from .robot import DubinsCar


def start_overlaps(robot: DubinsCar, problem: Problem) -> str:
    """A message if the robot disk at the start state already overlaps a set at t0, else ''."""
    p = shapely.points(problem.state[:2])
    if not problem.obstacle_union.is_empty:
        d = float(shapely.distance(problem.obstacle_union, p))
        if d < robot.radius:
            return (f"the robot disk (radius {robot.radius} m) at ({problem.state[0]:.3f}, {problem.state[1]:.3f}) "
                    f"already overlaps a static obstacle (centre {d:.3f} m from it)")
    for i, occ in enumerate(problem.humans):
        g = set_at(occ, problem.t0)
        if g.is_empty:
            continue
        d = float(shapely.distance(g, p))
        if d < robot.radius:
            return (f"the robot disk (radius {robot.radius} m) at ({problem.state[0]:.3f}, {problem.state[1]:.3f}) "
                    f"already overlaps human {i}'s set at t0 = {problem.t0:g} s (centre {d:.3f} m from it)")
    return ""


def overlapped_humans(robot: DubinsCar, problem: Problem) -> list:
    """Indices of the people whose set at t0 the robot disk at the start state overlaps (centre closer than the
    radius to the set), in the order of `problem.humans`."""
    p = shapely.points(problem.state[:2])
    return [i for i, occ in enumerate(problem.humans)
            if not (g := set_at(occ, problem.t0)).is_empty and float(shapely.distance(g, p)) < robot.radius]


def overlaps_obstacle(robot: DubinsCar, problem: Problem) -> bool:
    """Whether the robot disk at the start state overlaps a static obstacle."""
    return (not problem.obstacle_union.is_empty
            and float(shapely.distance(problem.obstacle_union, shapely.points(problem.state[:2]))) < robot.radius)


def goal_blocked(robot: DubinsCar, problem: Problem) -> str:
    """A message if the robot cannot stand at the goal (its disk there overlaps a static obstacle), else ''."""
    if problem.obstacle_union.is_empty:
        return ""
    d = float(shapely.distance(problem.obstacle_union, shapely.points(problem.goal)))
    if d < robot.radius:
        return (f"the goal ({problem.goal[0]:.3f}, {problem.goal[1]:.3f}) is {d:.3f} m from a static obstacle, "
                f"closer than the robot radius {robot.radius} m: the robot cannot stand there")
    return ""
