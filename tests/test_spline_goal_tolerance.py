"""The spline planner's goal tolerance: the goal costs end where the closed loop ends (the robot centre within
`goal_tolerance` of the goal), so the robot drives through the goal disk instead of creeping up to its centre."""
import math

import numpy as np
import pytest

from safeplan import DubinsCar, SplinePlanner
from safeplan.errors import PlannerError
from safeplan.metrics import GOAL_SLACK, compute_metrics
from safeplan.simulate import simulate

V_MAX = 1.0
TOL = 0.3


def free_space(distance: float, heading: float = 0.0, planner_tolerance=None) -> dict:
    """A scenario without people: from (0, 0, heading) at rest to (distance, 0), tolerance TOL, v_max V_MAX."""
    sc = {"name": "free", "world": {"bounds": [-2.0, -4.0, distance + 3.0, 4.0]},
          "robot": {"start": [0.0, 0.0, heading], "goal": [distance, 0.0], "goal_tolerance": TOL,
                    "v_max": V_MAX, "omega_max": 1.1, "radius": 0.2},
          "humans": [], "planner": {"kind": "spline", "horizon": 3.0, "dt": 0.1, "replan": 0.5},
          "run": {"duration": 20.0}}
    if planner_tolerance is not None:
        sc["planner"]["spline"] = {"goal_tolerance": planner_tolerance}
    return sc


def test_goal_gap_is_the_distance_to_the_disk_until_the_first_sample_inside():
    planner = SplinePlanner(DubinsCar(v_max=V_MAX), goal_tolerance=TOL)
    d = np.array([[1.0, 0.5, 0.29, 0.5, 1.0],      # enters the disk at the third sample, leaves it again
                  [2.0, 1.5, 1.0, 0.8, 0.6]])      # never enters
    np.testing.assert_allclose(planner.goal_gap(d), [[0.7, 0.2, 0.0, 0.0, 0.0], [1.7, 1.2, 0.7, 0.5, 0.3]])
    point = SplinePlanner(DubinsCar(v_max=V_MAX))
    np.testing.assert_array_equal(point.goal_gap(d), d)       # tolerance 0: the distances to the goal point


def test_goal_waypoints_cross_the_goal_on_the_line_from_the_robot():
    planner = SplinePlanner(DubinsCar(v_max=V_MAX), goal_tolerance=TOL)
    goal = np.array([1.2, 0.9])
    wps = planner.goal_waypoints(goal)
    assert len(wps) == 9 + 6
    np.testing.assert_allclose(wps[:9, :2], np.repeat(goal[None], 9, axis=0))
    beyond = wps[9:, :2]
    bearing = math.atan2(goal[1], goal[0])
    np.testing.assert_allclose(np.arctan2(beyond[:, 1], beyond[:, 0]), bearing)   # on the line through the goal
    np.testing.assert_allclose(np.sort(np.unique(np.round(np.hypot(*beyond.T) - np.hypot(*goal), 9))),
                               [0.5, 1.0])
    assert len(SplinePlanner(DubinsCar(v_max=V_MAX)).goal_waypoints(goal)) == 9
    assert len(planner.goal_waypoints(np.array([5.0, 0.0]))) == 0           # out of reach (v_max horizon 3 m)


def test_negative_goal_tolerance_is_rejected_by_name():
    with pytest.raises(PlannerError, match="goal_tolerance"):
        SplinePlanner(DubinsCar(), goal_tolerance=-0.1)


@pytest.mark.parametrize("distance", [0.8, 2.0, 4.0, 6.0])
def test_free_space_time_to_goal_is_near_the_straight_line_time(distance):
    """From rest, pointing at the goal: no faster than (distance - tolerance) / v_max (physics) and no more than
    0.05 s slower than the quickest motion that reaches v_max at the arc candidates' 2 m/s^2 (v_max / (2 a) =
    0.25 s lost); the planner that aims at the goal point (tolerance 0) stops on it and arrives later."""
    free = (distance - TOL - GOAL_SLACK) / V_MAX     # arrival counts within the tolerance plus GOAL_SLACK
    t = compute_metrics(simulate(free_space(distance)))["time_to_goal"]
    t_point = compute_metrics(simulate(free_space(distance, planner_tolerance=0.0)))["time_to_goal"]
    assert free - 1e-6 <= t <= free + V_MAX / (2 * 2.0) + 0.05
    assert t < t_point - 0.1


def test_turning_toward_a_near_goal_does_not_creep():
    """The goal 2 m away and 86 deg to the side: aiming at the goal point, the robot slows down to stop on it and
    arrives more than 0.2 s later than aiming at the disk, which arrives within 1.5 s of the
    straight-line time (the turn at v_max takes about 1.4 s)."""
    t = compute_metrics(simulate(free_space(2.0, heading=1.5)))["time_to_goal"]
    t_point = compute_metrics(simulate(free_space(2.0, heading=1.5, planner_tolerance=0.0)))["time_to_goal"]
    assert t <= (2.0 - TOL) / V_MAX + 1.5
    assert t < t_point - 0.2
