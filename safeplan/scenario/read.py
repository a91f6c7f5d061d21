"""Reading a scenario dict (the file's layout) into a validated `Scenario`: `scenario_from_dict`."""
from __future__ import annotations

import math
from pathlib import Path

import shapely
from shapely.geometry import Polygon, box as shapely_box

from reach.circumscribed import circumscribed_disk

from ..config import REQUIRED, Table, convert, is_number, nonneg, positive
from ..errors import ScenarioError
from .humans import check_free, read_human
from .spec import (PLANNER_KINDS, PREDICTOR_KINDS, Obstacle, PlannerConfig, PredictorConfig, RobotConfig,
                   RunConfig, Scenario, World)

#: Keys of [predictor.<kind>] that the scenario sets itself (from predictor.r0, predictor.gamma, the models).
SCENARIO_SET_OPTIONS = ("r0", "initial_radius", "gamma", "human", "speed")


def scenario_from_dict(data: dict, source: str = "<dict>", base=None, default_name: str = "scenario") -> Scenario:
    """Validate a scenario given as a dict in the file's layout (what `tomllib` gives, or `Scenario.to_dict()`).

    Parameters
    ----------
    data : dict
        The scenario (not modified).
    source : str
        Names it in error messages (the file path for a file).
    base : str or Path, optional
        The folder that relative paths (replay files, predictor.calibration) are read from (default: the
        current folder).
    default_name : str
        The name when `name` is not given.

    Returns a `Scenario`; raises `ScenarioError` naming the source, the key and the problem.
    """
    base = Path(base) if base is not None else Path.cwd()
    top = Table(data, source, "", ScenarioError)
    name = top.take("name", "str", default_name)
    description = top.take("description", "str", "")
    world = read_world(top.table("world", required=True))
    robot = read_robot(top.table("robot", required=True), world)
    humans_t = top.tables("humans")
    run = read_run(top.table("run"))
    humans = tuple(read_human(t, i, world, base) for i, t in enumerate(humans_t))
    names = [h.name for h in humans]
    for i, n in enumerate(names):
        if names.index(n) != i:
            raise ScenarioError(f"{source}: humans[{i}].name: {n!r} is used twice")
    predictor = read_predictor(top.table("predictor"), base)
    planner = read_planner(top.table("planner"))
    top.done()
    return Scenario(name, description, world, robot, humans, predictor, planner, run, source)


def read_world(t: Table) -> World:
    b = t.take("bounds", "vec4")
    if not (b[0] < b[2] and b[1] < b[3]):
        t.fail("bounds", f"must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax, got {list(b)}")
    enclosed = t.take("enclosed", "bool", False)
    obstacles = []
    for i, ot in enumerate(t.tables("obstacles")):
        oname = ot.take("name", "str", f"obstacle {i}")
        shapes = [k for k in ("polygon", "box", "circle") if ot.has(k)]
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
            geom = circumscribed_disk((c[0], c[1]), c[2], quad_segs=16)  # contains the whole circle
        if not geom.is_valid:
            ot.fail(kind, f"is not a valid polygon ({shapely.is_valid_reason(geom)})")
        if geom.area <= 0:
            ot.fail(kind, "has zero area")
        ot.done()
        obstacles.append(Obstacle(oname, geom))
    t.done()
    return World(b, tuple(obstacles), enclosed)


def read_robot(t: Table, world: World) -> RobotConfig:
    start = t.take("start", "vec3")
    goal = t.take("goal", "vec2")
    v_max = t.take("v_max", "float", 0.6, positive, "must be positive (m/s)")
    r = RobotConfig(
        start=start, goal=goal,
        speed=t.take("speed", "float", 0.0, lambda v: 0 <= v <= v_max, f"must lie in [0, v_max = {v_max}] m/s"),
        goal_tolerance=t.take("goal_tolerance", "float", 0.3, positive, "must be positive (m)"),
        v_max=v_max,
        omega_max=t.take("omega_max", "float", 1.1, positive, "must be positive (rad/s)"),
        radius=t.take("radius", "float", 0.2, nonneg, "must be non-negative (m)"),
        dt=t.take("dt", "float", 0.05, positive, "must be positive (s)"))
    check_free(t, "start", start, r.radius, world, "the robot start")
    check_free(t, "goal", goal, r.radius, world, "the robot goal")
    t.done()
    return r


def _options(t: Table, kinds) -> dict:
    """{kind: the keyword arguments of [<table>.<kind>]} (checked when the objects are built, see `validate`)."""
    return {k: t.table(k).rest() for k in kinds}


def _horizon(t: Table):
    """(horizon, {planner kind: horizon}) from `horizon`: seconds, or a table of seconds per planner kind."""
    raw = t.take("horizon", "any", 1.5)
    horizons = {}
    if isinstance(raw, dict):
        for k, v in raw.items():
            if k not in PLANNER_KINDS:
                t.fail("horizon", f"per-planner horizons are keyed by planner kind {PLANNER_KINDS}, got {k!r}")
            if not (is_number(v) and math.isfinite(v) and v > 0):
                t.fail("horizon", f"{k} = {v!r}: must be a positive number of seconds")
            horizons[k] = float(v)
        if not horizons:
            t.fail("horizon", "an empty table; give a number of seconds or {nlp = ..., spline = ...}")
        return max(horizons.values()), horizons
    horizon = convert(raw, "float", lambda pr: t.fail("horizon", pr + " or a table {nlp = .., spline = ..}"))
    if horizon <= 0:
        t.fail("horizon", f"must be positive (s), got {raw!r}")
    return horizon, horizons


def _calibration(t: Table, base: Path) -> str | None:
    """The resolved path of `calibration` (relative to the scenario file's folder), checked to be a file."""
    raw = t.take("calibration", "str", None)
    if raw is None:
        return None
    p = Path(raw) if Path(raw).is_absolute() else base / raw
    if p.is_dir():
        t.fail("calibration", f"{p} is a directory, not a calibration TOML file")
    if not p.is_file():
        t.fail("calibration", f"{p}: no such file (a relative path is read from the scenario file's folder)")
    return str(p.resolve())


def read_predictor(t: Table, base: Path) -> PredictorConfig:
    from .validate import predictor_class, refuse_booleans
    kind = t.take("kind", "str", "bafrs", choices=PREDICTOR_KINDS)
    horizon, horizons = _horizon(t)
    step = t.take("step", "float", 0.25, lambda v: 0 < v <= min([horizon, *horizons.values()]),
                  "must lie in (0, horizon] s")
    p = PredictorConfig(kind=kind, horizon=horizon, step=step, horizons=horizons,
                        gamma=t.take("gamma", "float", 1.0, nonneg, "must be non-negative (1/s)"),
                        r0=t.take("r0", "float", 0.15, positive, "must be positive (m)"),
                        clip_to_reach=t.take("clip_to_reach", "bool", True),
                        calibration=_calibration(t, base),
                        options=_options(t, PREDICTOR_KINDS))
    t.done()
    for k, opts in p.options.items():
        for bad in SCENARIO_SET_OPTIONS:
            if bad in opts:
                t.fail(f"{k}.{bad}", "set by the scenario (predictor.r0, predictor.gamma, humans[].model); "
                                     "remove it here")
        refuse_booleans(t.source, t.key(k), predictor_class(k), opts)
    return p


def _check_planner_horizon(t: Table, key: str, horizon: float, dt: float, dt_key: str, for_nlp: bool) -> None:
    """Refuse a planner horizon (s) that is not a whole multiple (>= 2) of dt (s), or, when the NLP planner uses it
    with its default control points (`for_nlp`), one shorter than its `MIN_HORIZON`; names `key` and the value."""
    from ..planners.nlp import MIN_HORIZON, default_control_points
    steps = horizon / dt
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        t.fail(key, f"must be a whole multiple of {dt_key} = {dt:g} s (the plan's samples), got {horizon!r} "
                    f"({steps:.4g} steps); e.g. {max(2, math.floor(steps)) * dt:g} or {max(2, math.ceil(steps)) * dt:g}")
    if round(steps) < 2:
        t.fail(key, f"must be at least 2 {dt_key} = {2 * dt:g} s, got {horizon!r}")
    if for_nlp and default_control_points(horizon) < 5:
        t.fail(key, f"must be at least {MIN_HORIZON:g} s, got {horizon!r}: the NLP planner (used with --planner nlp "
                    f"too) needs 5 spline control points, round(horizon / 0.3) + 3; or set "
                    f"planner.nlp.n_control_points")


def read_planner(t: Table) -> PlannerConfig:
    from .validate import planner_class, refuse_booleans
    kind = t.take("kind", "str", "nlp", choices=PLANNER_KINDS)
    dt = t.take("dt", "float", 0.1, positive, "must be positive (s)")
    horizon = t.take("horizon", "float", 3.0, positive, "must be positive (s)")
    replan = t.take("replan", "float", 0.5, lambda v: 0 < v <= horizon, f"must lie in (0, horizon = {horizon}] s")
    p = PlannerConfig(kind=kind, horizon=horizon, dt=dt, replan=replan, options=_options(t, PLANNER_KINDS))
    t.done()
    for k, opts in p.options.items():
        refuse_booleans(t.source, t.key(k), planner_class(k), opts)
    nlp_options = p.options.get("nlp", {})
    default_points = "n_control_points" not in nlp_options
    _check_planner_horizon(t, "horizon", horizon, dt, "planner.dt", default_points and "horizon" not in nlp_options)
    for k, opts in p.options.items():  # [planner.<kind>] may set its own horizon or dt
        if "horizon" in opts or "dt" in opts:
            sub = Table(opts, t.source, t.key(k), t.error)
            h = sub.take("horizon", "float", horizon, positive, "must be positive (s)")
            d = sub.take("dt", "float", dt, positive, "must be positive (s)")
            _check_planner_horizon(sub, "horizon" if "horizon" in opts else "dt", h, d,
                                   sub.key("dt") if "dt" in opts else "planner.dt", k == "nlp" and default_points)
    return p


def read_run(t: Table) -> RunConfig:
    r = RunConfig(duration=t.take("duration", "float", 20.0, positive, "must be positive (s)"),
                  seed=t.take("seed", "int", 0, nonneg, "must be non-negative"),
                  sense_dt=t.take("sense_dt", "float", 0.1, positive, "must be positive (s)"),
                  sensing_range=t.take("sensing_range", "float_or_inf", math.inf, positive, "must be positive (m)"),
                  personal_space=t.take("personal_space", "float", 0.8, nonneg, "must be non-negative (m)"),
                  stop_on_collision=t.take("stop_on_collision", "bool", True))
    t.done()
    return r


__all__ = ["REQUIRED", "SCENARIO_SET_OPTIONS", "scenario_from_dict", "read_world", "read_robot",
           "read_predictor", "read_planner", "read_run"]
