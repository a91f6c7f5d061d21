"""Scenario file texts shared by the scenario tests."""

#: The smallest complete scenario file: one person walking to (2, 0), modelled with two goals.
MINIMAL = """
[world]
bounds = [-3, -3, 3, 3]
[robot]
start = [2.0, 0.0, 3.14]
goal = [-2.0, 0.0]
[[humans]]
start = [0.0, 0.0]
[humans.behaviour]
kind = "goal"
goal = [2.0, 0.0]
[humans.model]
kind = "goal_directed"
goals = [[2.0, 2.0], [2.0, -2.0]]
"""
