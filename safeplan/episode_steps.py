"""What one replan of a closed-loop episode logs: `Step` (the robot state, the plan) and, per person, `HumanStep`
(the observation, the belief, the predicted `reach.Occupancy`, the prediction's wall time).

Both serialise to JSON-ready dicts (`to_dict` / `from_dict`; occupancies as exact hex WKB); `safeplan.Episode`
holds one `Step` per replan.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from reach import Occupancy

from .jsonable import to_jsonable


@dataclass
class HumanStep:
    """What the robot knew and predicted about one person at one replan.

    Parameters
    ----------
    observed : list of float or None, optional
        The measured position (x, y) (m); None when the person was not observed (absent or out of range).
    belief : list of float or None, optional
        The belief over the person model's hypotheses after the observations (probabilities summing to 1);
        None when the model has none.
    occupancy : reach.Occupancy or None, optional
        The prediction (m, s); None when the person was not predicted.
    predict_time : float, optional
        Wall time of `predictor.predict` (s), default 0.
    timing : dict, optional
        The predictor's `last_timing` split (phase name -> s).
    """

    observed: list | None = None          # (x, y) measured position, None if not observed (absent/far)
    belief: list | None = None            # the belief over the model's hypotheses, after the observations
    occupancy: Occupancy | None = None    # the prediction, None if not predicted
    predict_time: float = 0.0             # wall time of predictor.predict (s)
    timing: dict = field(default_factory=dict)   # the predictor's last_timing split

    def to_dict(self) -> dict:
        """A JSON-ready dict (the occupancy as `reach.Occupancy.to_dict`, exact hex WKB); read by `from_dict`."""
        return {"observed": self.observed, "belief": self.belief,
                "occupancy": None if self.occupancy is None else self.occupancy.to_dict(),
                "predict_time": self.predict_time, "timing": to_jsonable(self.timing)}

    @classmethod
    def from_dict(cls, d: dict) -> HumanStep:
        """The inverse of `to_dict`; a missing prediction time counts as 0, a missing timing as empty."""
        occ = d.get("occupancy")
        return cls(d.get("observed"), d.get("belief"), None if occ is None else Occupancy.from_dict(occ),
                   float(d.get("predict_time", 0.0)), dict(d.get("timing", {})))


@dataclass
class Step:
    """One replan: at time t (s) from robot_state (4,), the people's predictions, and the plan.

    Parameters
    ----------
    t : float
        The replan time (s).
    robot_state : list of float
        The robot state (x, y, heading, speed) at `t`, in m, m, rad, m/s.
    humans : list of HumanStep
        One entry per person of the scenario, in its order.
    plan : dict
        The plan, as `Plan.to_dict()`.
    plan_time : float
        Wall time of `planner.plan` (s).
    """

    t: float
    robot_state: list
    humans: list
    plan: dict
    plan_time: float

    @property
    def predict_time(self) -> float:
        """Summed prediction wall time over the people predicted at this step (s)."""
        return float(sum(h.predict_time for h in self.humans))

    @property
    def step_time(self) -> float:
        """Prediction plus planning wall time at this step (s)."""
        return self.predict_time + self.plan_time

    def to_dict(self) -> dict:
        """A JSON-ready dict (each person's entry as `HumanStep.to_dict`); read by `from_dict`."""
        return {"t": self.t, "robot_state": list(self.robot_state), "humans": [h.to_dict() for h in self.humans],
                "plan": self.plan, "plan_time": self.plan_time}

    @classmethod
    def from_dict(cls, d: dict) -> Step:
        """The inverse of `to_dict`."""
        return cls(float(d["t"]), list(d["robot_state"]), [HumanStep.from_dict(h) for h in d["humans"]],
                   dict(d["plan"]), float(d["plan_time"]))
