"""The closed loop's contact time on a turning robot: the true first contact (closed form), to within the metrics'
contact slack, so that an episode stopped there scores as a collision."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from safeplan import load_scenario, simulate
from safeplan.scenario import scenario_from_dict


class ArcPlanner:
    """Stand-in planner: holds (v, omega) over its horizon."""

    horizon, dt = 2.0, 0.1

    def __init__(self, v, omega):
        self.v, self.omega = v, omega

    def plan(self, state, goal, obstacles=(), humans=(), t0=0.0):
        return _Arc(t0 + self.dt * np.arange(21), self.v, self.omega)


class _Arc:
    status = "ok"

    def __init__(self, times, v, omega):
        self.times, self.controls = times, np.tile([v, omega], (len(times) - 1, 1))

    def control_at(self, t):
        return self.controls[0].copy()

    def to_dict(self):
        return {"status": "ok", "times": self.times.tolist(), "controls": self.controls.tolist()}


class NoPrediction:
    def __init__(self):
        self.last_timing = {"solve": 0.0}

    def predict(self, position, belief, times):
        from reach import Occupancy
        return Occupancy.from_disks(times, np.repeat(np.asarray(position)[None], len(times), 0), 0.01)


@pytest.mark.parametrize("t_star", [0.7137, 1.2261])
def test_a_turning_robot_meets_a_standing_person_at_the_closed_form_time(t_star):
    """The robot drives a circle of radius v / omega from the origin; a person stands 0.4 m (R + rho) ahead of it
    along the tangent at t_star, so the distance first falls to 0.4 m exactly then (brentq on the closed-form
    arc). The episode stops there and its metrics score the collision."""
    v, omega = 0.6, 1.1
    rad = v / omega

    def centre(t):
        return np.array([rad * math.sin(omega * t), rad * (1 - math.cos(omega * t))])

    tangent = np.array([math.cos(omega * t_star), math.sin(omega * t_star)])
    person = centre(t_star) + 0.4 * tangent
    t_true = brentq(lambda t: np.hypot(*(centre(t) - person)) - 0.4, 0.0, t_star + 1e-9)
    d = load_scenario("misspecified_goal").to_dict()
    d["robot"]["start"] = [0.0, 0.0, 0.0]
    d["robot"]["goal"] = [-2.0, -2.0]
    d["run"]["duration"] = 3.0
    d["humans"] = [dict(d["humans"][0], start=list(person), behaviour={"kind": "goal", "goal": list(person)})]
    ep = simulate(scenario_from_dict(d), predictor=NoPrediction(), planner=ArcPlanner(v, omega))
    assert ep.outcome["end_reason"] == "collision"
    assert ep.outcome["collisions"][0]["time"] == pytest.approx(t_true, abs=1e-5)
    assert ep.metrics()["collision"]
