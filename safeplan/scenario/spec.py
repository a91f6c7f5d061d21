"""The validated scenario: frozen dataclasses, one per table of a scenario file (see `safeplan.scenario`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from shapely.geometry import box as shapely_box
from shapely.geometry.base import BaseGeometry

from ..errors import ScenarioError
from ..recorded import STEP as ETHUCY_STEP, STEP_BIWI_ETH as BIWI_ETH_STEP  # noqa: F401 (seconds per 10 frame ids)

PREDICTOR_KINDS = ("bafrs", "bayes", "frs")
PLANNER_KINDS = ("nlp", "spline")
BEHAVIOUR_KINDS = ("goal", "waypoints", "wander", "stand", "replay")
MODEL_KINDS = ("goal_directed", "rational_irrational")


@dataclass(frozen=True)
class Obstacle:
    name: str
    geometry: BaseGeometry


@dataclass(frozen=True)
class World:
    """bounds (xmin, ymin, xmax, ymax) m; obstacles; enclosed: the bounds are walls for the planner."""

    bounds: tuple
    obstacles: tuple = ()
    enclosed: bool = False

    def geometries(self) -> list:
        """The static obstacles the planner avoids (shapely polygons), walls at the bounds included if enclosed."""
        geoms = [o.geometry for o in self.obstacles]
        if self.enclosed:
            xmin, ymin, xmax, ymax = self.bounds
            outer = shapely_box(xmin - 1.0, ymin - 1.0, xmax + 1.0, ymax + 1.0)
            geoms.append(outer.difference(shapely_box(xmin, ymin, xmax, ymax)))
        return geoms


@dataclass(frozen=True)
class RobotConfig:
    start: tuple               # (x, y, heading)
    goal: tuple                # (x, y)
    speed: float = 0.0
    goal_tolerance: float = 0.3
    v_max: float = 0.6
    omega_max: float = 1.1
    radius: float = 0.2
    dt: float = 0.05

    def car(self):
        from ..robot import DubinsCar
        return DubinsCar(v_max=self.v_max, omega_max=self.omega_max, radius=self.radius, dt=self.dt)

    @property
    def initial_state(self) -> np.ndarray:
        return np.array([*self.start, self.speed], dtype=float)


@dataclass(frozen=True)
class ModelConfig:
    """The robot's model of one person (a `reach.HumanModel`) and the prior of its belief."""

    kind: str
    prior: tuple
    speed: float
    goals: tuple = ()
    sigma: object = math.pi / 4      # float, or a tuple (one per goal)
    nominal_heading: float | None = None
    goal: tuple | None = None
    nominal: str = "fixed"           # "fixed" (nominal_heading / goal) or "observed"

    @property
    def n_lambda(self) -> int:
        return len(self.prior)

    def build(self, observed_heading: float | None = None):
        """The `reach.HumanModel` (for nominal = "observed", with the given observed heading, 0 if None)."""
        import reach
        if self.kind == "goal_directed":
            return reach.GoalDirectedHuman(np.array(self.goals, dtype=float), speed=self.speed,
                                           sigma=np.array(self.sigma, dtype=float) if isinstance(self.sigma, tuple)
                                           else self.sigma)
        if self.nominal == "observed":
            return reach.RationalIrrationalHuman(sigma=self.sigma, speed=self.speed,
                                                 nominal_heading=float(observed_heading or 0.0))
        if self.goal is not None:
            return reach.RationalIrrationalHuman(sigma=self.sigma, speed=self.speed, goal=self.goal)
        return reach.RationalIrrationalHuman(sigma=self.sigma, speed=self.speed,
                                             nominal_heading=self.nominal_heading or 0.0)


@dataclass(frozen=True)
class BehaviourConfig:
    """How a simulated person really walks; see `safeplan.agents.make_agent`."""

    kind: str
    goal: tuple | None = None
    heading_noise: float = 0.0
    noise_dt: float = 0.1
    then: str = "stand"
    waypoints: tuple = ()
    loop: bool = False
    turn_noise: float = 0.5
    track_times: tuple = ()          # replay: seconds (episode clock)
    track_positions: tuple = ()      # replay: ((x, y), ...) metres (world frame)
    source: str = ""                 # replay: where the track came from


@dataclass(frozen=True)
class HumanConfig:
    name: str
    start: tuple
    speed: float
    radius: float
    behaviour: BehaviourConfig
    model: ModelConfig

    @property
    def modelled_goal(self) -> bool | None:
        """For a goal-walker with a goal-directed model: whether its true goal is one the model knows."""
        if self.behaviour.kind != "goal" or self.model.kind != "goal_directed":
            return None
        return any(np.hypot(g[0] - self.behaviour.goal[0], g[1] - self.behaviour.goal[1]) < 1e-6
                   for g in self.model.goals)


@dataclass(frozen=True)
class PredictorConfig:
    """horizon: seconds predicted ahead (the largest, if `horizons` gives one per planner kind);
    calibration: the resolved path of a calibration TOML file (`predictor.calibration`), or None."""

    kind: str = "bafrs"
    horizon: float = 1.5
    step: float = 0.25
    gamma: float = 1.0
    r0: float = 0.15
    options: dict = field(default_factory=dict)   # kind -> keyword arguments of its constructor
    clip_to_reach: bool = True
    horizons: dict = field(default_factory=dict)  # planner kind -> seconds, when they differ
    calibration: str | None = None                # path of a calibration TOML file (checked to exist)

    def horizon_for(self, planner_kind: str | None) -> float:
        """The prediction horizon (s) used with a planner of this kind."""
        return float(self.horizons.get(planner_kind, self.horizon))

    def times(self, t0: float, horizon: float | None = None) -> np.ndarray:
        """Absolute prediction times t0, t0 + step, ..., t0 + horizon (s) (default: this config's horizon)."""
        h = self.horizon if horizon is None else min(float(horizon), self.horizon)
        n = max(1, int(round(h / self.step)))
        return t0 + np.linspace(0.0, h, n + 1)

    def kwargs(self, kind: str | None = None) -> dict:
        return dict(self.options.get(kind or self.kind, {}))


@dataclass(frozen=True)
class PlannerConfig:
    kind: str = "nlp"
    horizon: float = 3.0
    dt: float = 0.1
    replan: float = 0.5
    options: dict = field(default_factory=dict)

    def kwargs(self, kind: str | None = None) -> dict:
        return dict(self.options.get(kind or self.kind, {}))


@dataclass(frozen=True)
class RunConfig:
    duration: float = 20.0
    seed: int = 0
    sense_dt: float = 0.1
    sensing_range: float = math.inf
    personal_space: float = 0.8
    stop_on_collision: bool = True


@dataclass(frozen=True)
class Scenario:
    """One validated scenario (frozen), as `load_scenario` returns it.

    `with_options` gives a copy with another predictor, planner, seed or duration.

    Parameters
    ----------
    name : str
        Scenario name (default in a file: the file name).
    description : str
        Free text.
    world : World
        Bounds (xmin, ymin, xmax, ymax) in m, static obstacles, and whether the bounds are walls.
    robot : RobotConfig
        Start (x m, y m, heading rad), initial speed (m/s), goal (m), goal tolerance (m) and the DubinsCar
        limits.
    humans : tuple of HumanConfig
        Each person: how they really walk and the model the robot predicts them with.
    predictor : PredictorConfig
        Predictor kind ("bafrs", "bayes" or "frs"), horizon and step (s), gamma (1/s), r0 (m) and options.
    planner : PlannerConfig
        Planner kind ("nlp" or "spline"), horizon, dt and replan period (s) and options.
    run : RunConfig
        Duration (s), seed, sensing period (s) and range (m), personal space (m), stop on collision.
    source : str
        Where the scenario came from (the file path, or "<dict>"), used in error messages.
    """

    name: str
    description: str
    world: World
    robot: RobotConfig
    humans: tuple
    predictor: PredictorConfig
    planner: PlannerConfig
    run: RunConfig
    source: str = "<dict>"

    def with_options(self, predictor: str | None = None, planner: str | None = None, seed: int | None = None,
                     duration: float | None = None) -> "Scenario":
        """A copy with another predictor kind, planner kind, seed and/or duration (checked).

        Parameters
        ----------
        predictor : {"bafrs", "bayes", "frs"}, optional
            Predictor kind; default unchanged.
        planner : {"nlp", "spline"}, optional
            Planner kind; default unchanged.
        seed : int, optional
            Seed of the simulated humans, >= 0; default unchanged.
        duration : float, optional
            Episode duration, s, > 0; default unchanged.

        Returns
        -------
        Scenario
            The modified copy (this scenario is not changed).

        Raises
        ------
        ScenarioError
            Naming the key, when a value is not allowed.
        """
        out = self
        if predictor is not None:
            if predictor not in PREDICTOR_KINDS:
                raise ScenarioError(f"{self.source}: predictor.kind: {predictor!r} is not one of {PREDICTOR_KINDS}")
            out = replace(out, predictor=replace(out.predictor, kind=predictor))
        if planner is not None:
            if planner not in PLANNER_KINDS:
                raise ScenarioError(f"{self.source}: planner.kind: {planner!r} is not one of {PLANNER_KINDS}")
            out = replace(out, planner=replace(out.planner, kind=planner))
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ScenarioError(f"{self.source}: run.seed: must be a non-negative integer, got {seed!r}")
            out = replace(out, run=replace(out.run, seed=int(seed)))
        if duration is not None:
            if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
                raise ScenarioError(f"{self.source}: run.duration: must be a positive number of seconds, "
                                    f"got {duration!r}")
            out = replace(out, run=replace(out.run, duration=float(duration)))
        return out

    def to_dict(self) -> dict:
        """The scenario as a dict in the file's own layout.

        Returns
        -------
        dict
            JSON- and TOML-ready; `scenario_from_dict` reads it back (replay tracks are inlined, so the dict is
            self-contained).
        """
        from .write import scenario_to_dict
        return scenario_to_dict(self)

