"""Scenario files: TOML under `scenarios/`, loaded into validated, frozen dataclasses.

A scenario says everything one closed-loop episode needs: the world (bounds, static obstacles), the robot
(start, goal, limits), the humans (how each really walks, and the model the robot uses to predict them),
the predictor and planner settings, and the run (duration, seed, sensing). `load_scenario(path)` reads and
checks a file; every problem raises `ScenarioError` naming the file, the key and what is wrong (an unknown
key, a missing field, a wrong type, a polygon that is not valid, a start inside an obstacle, ...).

File format (every key; see `scenarios/*.toml` for complete examples, and the README, section "Scenario files"):

    name = "misspecified_goal"            # optional, default: the file name
    description = "..."                   # optional

    [world]
    bounds = [xmin, ymin, xmax, ymax]     # metres: plot extent, where wanderers stay, and the sensing area
    enclosed = false                      # true: the bounds are walls the planner must avoid
    [[world.obstacles]]                   # any number; exactly one of polygon / box / circle
    name = "wall"                         # optional
    polygon = [[x, y], [x, y], ...]       # a simple polygon (>= 3 corners); or
    box = [xmin, ymin, xmax, ymax]        # an axis-aligned rectangle; or
    circle = [x, y, radius]

    [robot]
    start = [x, y, heading]               # m, m, rad (heading from +x, counter-clockwise)
    speed = 0.0                           # initial speed, m/s
    goal = [x, y]
    goal_tolerance = 0.3                  # reached when the centre is this close to the goal (m)
    v_max = 0.6; omega_max = 1.1; radius = 0.2; dt = 0.05   # DubinsCar limits (m/s, rad/s, m, s)

    [[humans]]                            # any number
    name = "h0"; radius = 0.2; speed = 0.6        # true walking speed (m/s)
    start = [x, y]                        # not for a replay (it starts where its track does)
    [humans.behaviour]                    # how the person really walks (see safeplan.agents)
    kind = "goal"                         # toward `goal`, heading noise `heading_noise` (rad) redrawn every
                                          #   `noise_dt` s; stops there (or `then = "wander"`)
         | "waypoints"                    # scripted: straight lines through `waypoints`, `loop = false`
         | "wander"                       # heading random walk, `turn_noise` rad/sqrt(s), inside the bounds
         | "stand"                        # does not move
         | "replay"                       # a recorded track: `file` (ETH/UCY text, relative to this file) and
                                          #   `pedestrian` id, or inline `times` + `positions`; `time_step` s
                                          #   per `frame_step` frame ids (default 0.4 s, biwi_eth 0.667 s);
                                          #   `start_frame` (frame id at t = 0), `origin` subtracted
    [humans.model]                        # what the robot believes
    kind = "goal_directed"                # `goals` [[x, y], ...] (>= 2), `sigma` rad (scalar or per goal)
         | "rational_irrational"          # `sigma`, and `nominal_heading` (rad) or `goal` [x, y] or
                                          #   `nominal = "observed"` (the heading last observed)
    speed = 0.6                           # model speed (default: the human's speed)
    prior = [0.5, 0.5]                    # one probability per hypothesis

    [predictor]
    kind = "bafrs" | "bayes" | "frs"
    horizon = 1.5                         # s predicted ahead at every replan, or one per planner kind:
                                          #   horizon = {nlp = 3.0, spline = 1.5}
    step = 0.25                           # s between predicted sets
    gamma = 1.0                           # observation rate of the belief (1/s), tracker and BA-FRS alike
    r0 = 0.1                              # initial disk around the measured position (m)
    clip_to_reach = true                  # intersect every set with the disk r0 + v (t - t_k): the exact full
                                          #   FRS at the model's speed v (trims grid margins beyond it)
    [predictor.bafrs]                     # keyword arguments of reach.BAFRSPredictor (delta, cell, ...)
    [predictor.bayes]                     # of reach.BayesPredictor (mass, cell, dt, ...)
    [predictor.frs]                       # of reach.FullFRSPredictor (cell, ...)

    [planner]
    kind = "nlp" | "spline"
    horizon = 3.0; dt = 0.1               # s
    replan = 0.5                          # s between replans (the executed part of every plan)
    [planner.nlp]                         # keyword arguments of safeplan.NLPPlanner (may override horizon, dt)
    [planner.spline]                      # of safeplan.SplinePlanner (may override horizon, dt)
    (predictions look min(predictor.horizon, the planner's horizon) ahead)

    [run]
    duration = 20.0                       # s, the episode ends at the goal or here
    seed = 0                              # randomness of the simulated humans
    sense_dt = 0.1                        # s between position observations (headings come from them)
    sensing_range = inf                   # m: humans farther away are not predicted
    personal_space = 0.8                  # m, centre-to-centre (for the metric "time within personal space")
    stop_on_collision = true              # the episode ends at the first contact (as in CrowdNav)
"""
from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import Point, Polygon, box as shapely_box
from shapely.geometry.base import BaseGeometry

from .errors import ScenarioError

REQUIRED = object()
PREDICTOR_KINDS = ("bafrs", "bayes", "frs")
PLANNER_KINDS = ("nlp", "spline")
BEHAVIOUR_KINDS = ("goal", "waypoints", "wander", "stand", "replay")
MODEL_KINDS = ("goal_directed", "rational_irrational")
# seconds per 10 frame ids in the ETH/UCY files (see safeplan/data/ethucy/README.md)
ETHUCY_STEP = 0.4
BIWI_ETH_STEP = 10.0 / 15.0

#: The shipped scenarios: the top-level `scenarios/` folder of the project.
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
DEFAULT_SCENARIO = "misspecified_goal"


# -- the dataclasses ---------------------------------------------------------------------------------------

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
        from .robot import DubinsCar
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
    """horizon: seconds predicted ahead (the largest, if `horizons` gives one per planner kind)."""

    kind: str = "bafrs"
    horizon: float = 1.5
    step: float = 0.25
    gamma: float = 1.0
    r0: float = 0.1
    options: dict = field(default_factory=dict)   # kind -> keyword arguments of its constructor
    clip_to_reach: bool = True
    horizons: dict = field(default_factory=dict)  # planner kind -> seconds, when they differ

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
    """One validated scenario. `with_options` gives a copy with another predictor, planner, seed or duration."""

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
        """A copy with another predictor kind, planner kind, seed and/or duration (checked)."""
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
        """A JSON- and TOML-ready dict in the file's own layout; `scenario_from_dict` reads it back (replay
        tracks are inlined, so the dict is self-contained)."""
        return _scenario_to_dict(self)


# -- reading -----------------------------------------------------------------------------------------------

class _Table:
    """A TOML table being read: `take` pops known keys with checks; `done` rejects whatever is left."""

    def __init__(self, data, source: str, path: str):
        if not isinstance(data, dict):
            raise ScenarioError(f"{source}: {path or 'top level'}: must be a table, got {_describe(data)}")
        self.data = dict(data)
        self.source = source
        self.path = path
        self.known: list[str] = []

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def fail(self, name: str, problem: str):
        raise ScenarioError(f"{self.source}: {self.key(name)}: {problem}")

    def take(self, name: str, kind: str, default=REQUIRED, check=None, problem: str = ""):
        self.known.append(name)
        if name not in self.data:
            if default is REQUIRED:
                self.fail(name, "missing (required)")
            return default
        raw = self.data.pop(name)
        value = _convert(raw, kind, lambda p: self.fail(name, p))
        if check is not None and not check(value):
            self.fail(name, f"{problem}, got {raw!r}")
        return value

    def table(self, name: str, required: bool = False) -> "_Table":
        self.known.append(name)
        if name not in self.data:
            if required:
                self.fail(name, "missing (required table)")
            return _Table({}, self.source, self.key(name))
        return _Table(self.data.pop(name), self.source, self.key(name))

    def tables(self, name: str) -> list:
        self.known.append(name)
        raw = self.data.pop(name, [])
        if not isinstance(raw, list):
            self.fail(name, f"must be an array of tables ([[{self.key(name)}]]), got {_describe(raw)}")
        return [_Table(item, self.source, f"{self.key(name)}[{i}]") for i, item in enumerate(raw)]

    def done(self):
        for name in self.data:
            hint = difflib.get_close_matches(name, self.known, n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else f" (known keys: {', '.join(sorted(self.known))})"
            self.fail(name, f"unknown key{extra}")


def _describe(v) -> str:
    return f"{type(v).__name__} {v!r}"[:80]


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _convert(raw, kind: str, fail):
    if kind == "float":
        if not _num(raw) or not math.isfinite(float(raw)):
            fail(f"must be a finite number, got {_describe(raw)}")
        return float(raw)
    if kind == "float_or_inf":
        if not _num(raw) or math.isnan(float(raw)):
            fail(f"must be a number, got {_describe(raw)}")
        return float(raw)
    if kind == "int":
        if isinstance(raw, bool) or not isinstance(raw, int):
            fail(f"must be an integer, got {_describe(raw)}")
        return int(raw)
    if kind == "bool":
        if not isinstance(raw, bool):
            fail(f"must be true or false, got {_describe(raw)}")
        return raw
    if kind == "str":
        if not isinstance(raw, str):
            fail(f"must be a string, got {_describe(raw)}")
        return raw
    if kind == "any":
        return raw
    if kind.startswith("vec"):
        n = int(kind[3:])
        if not isinstance(raw, list) or len(raw) != n or not all(_num(v) and math.isfinite(v) for v in raw):
            fail(f"must be a list of {n} finite numbers, got {_describe(raw)}")
        return tuple(float(v) for v in raw)
    if kind == "floats":
        if not isinstance(raw, list) or not raw or not all(_num(v) and math.isfinite(v) for v in raw):
            fail(f"must be a non-empty list of finite numbers, got {_describe(raw)}")
        return tuple(float(v) for v in raw)
    if kind == "points":
        if (not isinstance(raw, list) or not raw or not all(
                isinstance(p, list) and len(p) == 2 and all(_num(v) and math.isfinite(v) for v in p) for p in raw)):
            fail(f"must be a non-empty list of [x, y] pairs of finite numbers, got {_describe(raw)}")
        return tuple((float(p[0]), float(p[1])) for p in raw)
    raise AssertionError(kind)


def _positive(v):
    return v > 0


def _nonneg(v):
    return v >= 0


def load_scenario(path) -> Scenario:
    """Read and validate a scenario: a TOML file path, or the name of a shipped one (see `find_scenario`)."""
    p = find_scenario(path)
    try:
        with open(p, "rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise ScenarioError(f"{p}: cannot be read: {exc}") from None
    return scenario_from_dict(data, source=str(p), base=p.parent, default_name=p.stem)


def find_scenario(name_or_path) -> Path:
    """A scenario file: an existing path, or a shipped scenario's name (with or without .toml) in SCENARIO_DIR."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    for cand in (p.with_suffix(".toml") if p.suffix != ".toml" else p,
                 SCENARIO_DIR / p.name, SCENARIO_DIR / (p.name + ".toml")):
        if cand.is_file():
            return cand
    shipped = ", ".join(list_scenarios()) or "none found"
    raise ScenarioError(f"{name_or_path}: no such scenario file (shipped scenarios in {SCENARIO_DIR}: {shipped})")


def list_scenarios() -> list:
    """Names of the shipped scenarios."""
    if not SCENARIO_DIR.is_dir():
        return []
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def scenario_from_dict(data: dict, source: str = "<dict>", base=None, default_name: str = "scenario") -> Scenario:
    """Validate a scenario given as a dict in the file's layout (what `tomllib` gives, or `Scenario.to_dict()`).

    `source` names it in error messages; `base` is the folder that relative replay files are read from.
    """
    base = Path(base) if base is not None else Path.cwd()
    top = _Table(data, source, "")
    name = top.take("name", "str", default_name)
    description = top.take("description", "str", "")
    world = _read_world(top.table("world", required=True))
    robot = _read_robot(top.table("robot", required=True), world)
    humans_t = top.tables("humans")
    run = _read_run(top.table("run"))
    humans = tuple(_read_human(t, i, world, base, run) for i, t in enumerate(humans_t))
    names = [h.name for h in humans]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise ScenarioError(f"{source}: humans[{i}].name: {n!r} is used twice")
    predictor = _read_predictor(top.table("predictor"))
    planner = _read_planner(top.table("planner"), robot)
    top.done()
    return Scenario(name, description, world, robot, humans, predictor, planner, run, source)


def _read_world(t: _Table) -> World:
    b = t.take("bounds", "vec4")
    if not (b[0] < b[2] and b[1] < b[3]):
        t.fail("bounds", f"must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax, got {list(b)}")
    enclosed = t.take("enclosed", "bool", False)
    obstacles = []
    for i, ot in enumerate(t.tables("obstacles")):
        oname = ot.take("name", "str", f"obstacle {i}")
        shapes = [k for k in ("polygon", "box", "circle") if k in ot.data]
        if len(shapes) != 1:
            ot.fail("polygon", f"give exactly one of polygon, box or circle (got {shapes or 'none'})")
        kind = shapes[0]
        if kind == "polygon":
            pts = ot.take("polygon", "points")
            if len(pts) < 3:
                ot.fail("polygon", f"needs at least 3 corners, got {len(pts)}")
            geom = Polygon(pts)
        elif kind == "box":
            bx = ot.take("box", "vec4")
            if not (bx[0] < bx[2] and bx[1] < bx[3]):
                ot.fail("box", f"must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax, got {list(bx)}")
            geom = shapely_box(*bx)
        else:
            c = ot.take("circle", "vec3")
            if c[2] <= 0:
                ot.fail("circle", f"must be [x, y, radius] with radius > 0, got {list(c)}")
            geom = Point(c[0], c[1]).buffer(c[2], quad_segs=16)
        if not geom.is_valid:
            ot.fail(kind, f"is not a valid polygon ({shapely.is_valid_reason(geom)})")
        if geom.area <= 0:
            ot.fail(kind, "has zero area")
        ot.done()
        obstacles.append(Obstacle(oname, geom))
    t.done()
    return World(b, tuple(obstacles), enclosed)


def _check_free(t: _Table, key: str, xy, radius: float, world: World, what: str):
    """Reject a position outside the bounds or whose disk of `radius` overlaps an obstacle."""
    xmin, ymin, xmax, ymax = world.bounds
    if not (xmin <= xy[0] <= xmax and ymin <= xy[1] <= ymax):
        t.fail(key, f"{what} ({xy[0]:g}, {xy[1]:g}) is outside the world bounds {list(world.bounds)}")
    p = Point(xy[0], xy[1])
    for k, o in enumerate(world.obstacles):
        d = o.geometry.distance(p)
        if o.geometry.contains(p) or d < radius:
            where = "inside" if o.geometry.contains(p) else f"{d:.3f} m from (closer than the radius {radius:g} m)"
            t.fail(key, f"{what} ({xy[0]:g}, {xy[1]:g}) is {where} obstacle {o.name!r} (world.obstacles[{k}])")


def _read_robot(t: _Table, world: World) -> RobotConfig:
    start = t.take("start", "vec3")
    goal = t.take("goal", "vec2")
    v_max = t.take("v_max", "float", 0.6, _positive, "must be positive (m/s)")
    r = RobotConfig(
        start=start, goal=goal,
        speed=t.take("speed", "float", 0.0, lambda v: 0 <= v <= v_max, f"must lie in [0, v_max = {v_max}] m/s"),
        goal_tolerance=t.take("goal_tolerance", "float", 0.3, _positive, "must be positive (m)"),
        v_max=v_max,
        omega_max=t.take("omega_max", "float", 1.1, _positive, "must be positive (rad/s)"),
        radius=t.take("radius", "float", 0.2, _nonneg, "must be non-negative (m)"),
        dt=t.take("dt", "float", 0.05, _positive, "must be positive (s)"))
    _check_free(t, "start", start, r.radius, world, "the robot start")
    _check_free(t, "goal", goal, r.radius, world, "the robot goal")
    t.done()
    return r


def _read_model(t: _Table, speed: float) -> ModelConfig:
    kind = t.take("kind", "str", REQUIRED, lambda v: v in MODEL_KINDS, f"must be one of {MODEL_KINDS}")
    mspeed = t.take("speed", "float", speed, _positive, "must be positive (m/s)")
    if kind == "goal_directed":
        goals = t.take("goals", "points")
        if len(goals) < 2:
            t.fail("goals", f"a goal-directed model needs at least two goals, got {len(goals)}")
        raw_sigma = t.take("sigma", "any", math.pi / 4)
        if isinstance(raw_sigma, list):
            sigma = _convert(raw_sigma, "floats", lambda p: t.fail("sigma", p))
            if len(sigma) != len(goals) or min(sigma) <= 0:
                t.fail("sigma", f"must be one positive value per goal ({len(goals)}), got {raw_sigma!r}")
        else:
            sigma = _convert(raw_sigma, "float", lambda p: t.fail("sigma", p))
            if sigma <= 0:
                t.fail("sigma", f"must be positive (rad), got {raw_sigma!r}")
        n = len(goals)
        extra = dict(goals=goals, sigma=sigma)
    else:
        sigma = t.take("sigma", "float", 0.1, _positive, "must be positive (rad)")
        nominal = t.take("nominal", "str", "fixed", lambda v: v in ("fixed", "observed"),
                         "must be 'fixed' or 'observed'")
        heading = t.take("nominal_heading", "float", None)
        goal = t.take("goal", "vec2", None)
        if heading is not None and goal is not None:
            t.fail("goal", "give nominal_heading or goal, not both")
        if nominal == "observed" and (heading is not None or goal is not None):
            t.fail("nominal", "nominal = 'observed' takes neither nominal_heading nor goal")
        n = 2
        extra = dict(sigma=sigma, nominal_heading=heading, goal=goal, nominal=nominal)
    prior = t.take("prior", "floats", tuple([1.0 / n] * n))
    if len(prior) != n or min(prior) < 0 or abs(sum(prior) - 1) > 1e-6:
        t.fail("prior", f"must be {n} non-negative probabilities summing to one (one per hypothesis), "
                        f"got {list(prior)}")
    t.done()
    return ModelConfig(kind=kind, prior=prior, speed=mspeed, **extra)


def _read_track(t: _Table, base: Path, run: RunConfig):
    """(times, positions, source) of a replay behaviour, from a file or inline."""
    if "times" in t.data or "positions" in t.data:
        times = t.take("times", "floats")
        pos = t.take("positions", "points")
        if len(times) != len(pos):
            t.fail("positions", f"has {len(pos)} points but times has {len(times)}")
        if len(times) < 2 or np.any(np.diff(times) <= 0):
            t.fail("times", "must be at least two strictly increasing times (s)")
        return times, pos, t.take("source", "str", "inline")
    fname = t.take("file", "str")
    ped = t.take("pedestrian", "int")
    default_step = BIWI_ETH_STEP if "biwi_eth" in Path(fname).name else ETHUCY_STEP
    step = t.take("time_step", "float", default_step, _positive, "must be positive (s per frame_step frame ids)")
    frame_step = t.take("frame_step", "int", 10, _positive, "must be a positive number of frame ids")
    start_frame = t.take("start_frame", "float", None)
    origin = t.take("origin", "vec2", (0.0, 0.0))
    path = (base / fname) if not Path(fname).is_absolute() else Path(fname)
    try:
        rows = np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as exc:
        t.fail("file", f"cannot read {path}: {exc}")
    if rows.shape[1] < 4:
        t.fail("file", f"{path}: expected rows 'frame ped x y', got {rows.shape[1]} columns")
    mine = rows[rows[:, 1] == ped]
    if len(mine) < 2:
        have = np.unique(rows[:, 1]).astype(int)
        t.fail("pedestrian", f"pedestrian {ped} has {len(mine)} rows in {path} (ids there: "
                             f"{', '.join(map(str, have[:20]))}{' ...' if len(have) > 20 else ''})")
    mine = mine[np.argsort(mine[:, 0])]
    f0 = float(mine[0, 0]) if start_frame is None else start_frame
    times = (mine[:, 0] - f0) * step / frame_step
    pos = mine[:, 2:4] - np.asarray(origin)
    return (tuple(times.tolist()), tuple(map(tuple, pos.tolist())),
            f"{fname} pedestrian {ped} ({step:g} s per {frame_step} frames)")


def _read_behaviour(t: _Table, base: Path, world: World, run: RunConfig) -> BehaviourConfig:
    kind = t.take("kind", "str", REQUIRED, lambda v: v in BEHAVIOUR_KINDS, f"must be one of {BEHAVIOUR_KINDS}")
    if kind == "goal":
        b = BehaviourConfig(kind, goal=t.take("goal", "vec2"),
                            heading_noise=t.take("heading_noise", "float", 0.0, _nonneg, "must be non-negative (rad)"),
                            noise_dt=t.take("noise_dt", "float", 0.1, _positive, "must be positive (s)"),
                            then=t.take("then", "str", "stand", lambda v: v in ("stand", "wander"),
                                        "must be 'stand' or 'wander'"),
                            turn_noise=t.take("turn_noise", "float", 0.5, _nonneg, "must be non-negative"))
    elif kind == "waypoints":
        b = BehaviourConfig(kind, waypoints=t.take("waypoints", "points"), loop=t.take("loop", "bool", False))
    elif kind == "wander":
        b = BehaviourConfig(kind, turn_noise=t.take("turn_noise", "float", 0.5, _nonneg,
                                                    "must be non-negative (rad/sqrt(s))"),
                            noise_dt=t.take("noise_dt", "float", 0.1, _positive, "must be positive (s)"))
    elif kind == "stand":
        b = BehaviourConfig(kind)
    else:
        times, pos, src = _read_track(t, base, run)
        b = BehaviourConfig(kind, track_times=tuple(times), track_positions=tuple(pos), source=src)
    t.done()
    return b


def _read_human(t: _Table, i: int, world: World, base: Path, run: RunConfig) -> HumanConfig:
    name = t.take("name", "str", f"h{i}")
    speed = t.take("speed", "float", 0.6, _positive, "must be positive (m/s)")
    radius = t.take("radius", "float", 0.2, _nonneg, "must be non-negative (m)")
    bt = t.table("behaviour", required=True)
    is_replay = bt.data.get("kind") == "replay"
    start = t.take("start", "vec2", None if is_replay else REQUIRED)
    behaviour = _read_behaviour(bt, base, world, run)
    if is_replay:
        if start is not None:
            t.fail("start", "a replayed person starts where the track does; remove start")
        start = tuple(np.interp(0.0, behaviour.track_times, np.array(behaviour.track_positions)[:, k])
                      for k in range(2))
    else:
        _check_free(t, "start", start, radius, world, "the human start")
    if behaviour.kind == "goal":
        _check_free(bt, "goal", behaviour.goal, 0.0, world, "the human goal")
    for k, w in enumerate(behaviour.waypoints):
        _check_free(bt, f"waypoints[{k}]", w, 0.0, world, "the waypoint")
    model = _read_model(t.table("model", required=True), speed)
    t.done()
    return HumanConfig(name, tuple(float(v) for v in start), speed, radius, behaviour, model)


def _options(t: _Table, kinds) -> dict:
    out = {}
    for k in kinds:
        sub = t.table(k)
        out[k] = dict(sub.data)
        sub.data.clear()
    return out


def _read_predictor(t: _Table) -> PredictorConfig:
    kind = t.take("kind", "str", "bafrs", lambda v: v in PREDICTOR_KINDS, f"must be one of {PREDICTOR_KINDS}")
    raw = t.take("horizon", "any", 1.5)
    horizons = {}
    if isinstance(raw, dict):
        for k, v in raw.items():
            if k not in PLANNER_KINDS:
                t.fail("horizon", f"per-planner horizons are keyed by planner kind {PLANNER_KINDS}, got {k!r}")
            if not (_num(v) and math.isfinite(v) and v > 0):
                t.fail("horizon", f"{k} = {v!r}: must be a positive number of seconds")
            horizons[k] = float(v)
        if not horizons:
            t.fail("horizon", "an empty table; give a number of seconds or {nlp = ..., spline = ...}")
        horizon = max(horizons.values())
    else:
        horizon = _convert(raw, "float", lambda pr: t.fail("horizon", pr + " or a table {nlp = .., spline = ..}"))
        if horizon <= 0:
            t.fail("horizon", f"must be positive (s), got {raw!r}")
    step = t.take("step", "float", 0.25, lambda v: 0 < v <= min([horizon, *horizons.values()]),
                  f"must lie in (0, horizon] s")
    p = PredictorConfig(kind=kind, horizon=horizon, step=step, horizons=horizons,
                        gamma=t.take("gamma", "float", 1.0, _nonneg, "must be non-negative (1/s)"),
                        r0=t.take("r0", "float", 0.1, _positive, "must be positive (m)"),
                        clip_to_reach=t.take("clip_to_reach", "bool", True),
                        options=_options(t, PREDICTOR_KINDS))
    t.done()
    for k, opts in p.options.items():
        for bad in ("r0", "initial_radius", "gamma", "human", "speed"):
            if bad in opts:
                raise ScenarioError(f"{t.source}: predictor.{k}.{bad}: set by the scenario (predictor.r0, "
                                    f"predictor.gamma, humans[].model); remove it here")
    return p


def _read_planner(t: _Table, robot: RobotConfig) -> PlannerConfig:
    kind = t.take("kind", "str", "nlp", lambda v: v in PLANNER_KINDS, f"must be one of {PLANNER_KINDS}")
    dt = t.take("dt", "float", 0.1, _positive, "must be positive (s)")
    horizon = t.take("horizon", "float", 3.0, lambda v: v >= 2 * dt, f"must be at least 2 dt = {2 * dt:g} s")
    replan = t.take("replan", "float", 0.5, lambda v: 0 < v <= horizon, f"must lie in (0, horizon = {horizon}] s")
    p = PlannerConfig(kind=kind, horizon=horizon, dt=dt, replan=replan, options=_options(t, PLANNER_KINDS))
    t.done()
    return p


def _read_run(t: _Table) -> RunConfig:
    r = RunConfig(duration=t.take("duration", "float", 20.0, _positive, "must be positive (s)"),
                  seed=t.take("seed", "int", 0, _nonneg, "must be non-negative"),
                  sense_dt=t.take("sense_dt", "float", 0.1, _positive, "must be positive (s)"),
                  sensing_range=t.take("sensing_range", "float_or_inf", math.inf, _positive, "must be positive (m)"),
                  personal_space=t.take("personal_space", "float", 0.8, _nonneg, "must be non-negative (m)"),
                  stop_on_collision=t.take("stop_on_collision", "bool", True))
    t.done()
    return r


# -- writing -----------------------------------------------------------------------------------------------

def _geom_to_dict(o: Obstacle) -> dict:
    g = o.geometry
    return {"name": o.name, "polygon": [list(c) for c in list(g.exterior.coords)[:-1]]}


def _scenario_to_dict(s: Scenario) -> dict:
    def clean(d):
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items() if v is not None}

    humans = []
    for h in s.humans:
        b = h.behaviour
        if b.kind == "goal":
            beh = dict(kind="goal", goal=list(b.goal), heading_noise=b.heading_noise, noise_dt=b.noise_dt,
                       then=b.then, turn_noise=b.turn_noise)
        elif b.kind == "waypoints":
            beh = dict(kind="waypoints", waypoints=[list(w) for w in b.waypoints], loop=b.loop)
        elif b.kind == "wander":
            beh = dict(kind="wander", turn_noise=b.turn_noise, noise_dt=b.noise_dt)
        elif b.kind == "stand":
            beh = dict(kind="stand")
        else:
            beh = dict(kind="replay", times=list(b.track_times), positions=[list(p) for p in b.track_positions],
                       source=b.source)
        m = h.model
        if m.kind == "goal_directed":
            model = dict(kind=m.kind, goals=[list(g) for g in m.goals],
                         sigma=list(m.sigma) if isinstance(m.sigma, tuple) else m.sigma)
        else:
            model = clean(dict(kind=m.kind, sigma=m.sigma, nominal=m.nominal, nominal_heading=m.nominal_heading,
                               goal=m.goal))
        model.update(speed=m.speed, prior=list(m.prior))
        hd = dict(name=h.name, speed=h.speed, radius=h.radius, behaviour=beh, model=model)
        if b.kind != "replay":
            hd["start"] = list(h.start)
        humans.append(hd)
    run = clean(vars(s.run).copy())
    if not math.isfinite(run.get("sensing_range", 0.0)):
        del run["sensing_range"]  # infinite: the default (and not representable in strict JSON or TOML)
    r = s.robot
    return {
        "name": s.name, "description": s.description,
        "world": {"bounds": list(s.world.bounds), "enclosed": s.world.enclosed,
                  "obstacles": [_geom_to_dict(o) for o in s.world.obstacles]},
        "robot": dict(start=list(r.start), goal=list(r.goal), speed=r.speed, goal_tolerance=r.goal_tolerance,
                      v_max=r.v_max, omega_max=r.omega_max, radius=r.radius, dt=r.dt),
        "humans": humans,
        "predictor": dict(kind=s.predictor.kind, horizon=dict(s.predictor.horizons) or s.predictor.horizon,
                          step=s.predictor.step,
                          gamma=s.predictor.gamma, r0=s.predictor.r0, clip_to_reach=s.predictor.clip_to_reach,
                          **{k: dict(v) for k, v in s.predictor.options.items() if v}),
        "planner": dict(kind=s.planner.kind, horizon=s.planner.horizon, dt=s.planner.dt, replan=s.planner.replan,
                        **{k: dict(v) for k, v in s.planner.options.items() if v}),
        "run": run,
    }
