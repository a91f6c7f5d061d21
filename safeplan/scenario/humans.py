"""Reading the `[[humans]]` tables of a scenario: how each person really walks and the robot's model of them."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from shapely.geometry import Point

from ..config import REQUIRED, Table, convert, nonneg, positive
from ..recorded import MAX_SPEED, RecordingError, default_step, read_ethucy
from .spec import BEHAVIOUR_KINDS, MODEL_KINDS, BehaviourConfig, HumanConfig, ModelConfig, World


def check_free(t: Table, key: str, xy, radius: float, world: World, what: str):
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


def read_model(t: Table, speed: float) -> ModelConfig:
    kind = t.take("kind", "str", REQUIRED, choices=MODEL_KINDS)
    mspeed = t.take("speed", "float", speed, positive, "must be positive (m/s)")
    if kind == "goal_directed":
        goals = t.take("goals", "points")
        if len(goals) < 2:
            t.fail("goals", f"a goal-directed model needs at least two goals, got {len(goals)}")
        raw_sigma = t.take("sigma", "any", math.pi / 4)
        if isinstance(raw_sigma, list):
            sigma = convert(raw_sigma, "floats", lambda p: t.fail("sigma", p))
            if len(sigma) != len(goals) or min(sigma) <= 0:
                t.fail("sigma", f"must be one positive value per goal ({len(goals)}), got {raw_sigma!r}")
        else:
            sigma = convert(raw_sigma, "float", lambda p: t.fail("sigma", p))
            if sigma <= 0:
                t.fail("sigma", f"must be positive (rad), got {raw_sigma!r}")
        n = len(goals)
        extra = dict(goals=goals, sigma=sigma)
    else:
        sigma = t.take("sigma", "float", 0.1, positive, "must be positive (rad)")
        nominal = t.take("nominal", "str", "fixed", choices=("fixed", "observed"))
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


def _check_speeds(t: Table, times, pos):
    """Reject an inline track in which the person moves faster than MAX_SPEED between two knots."""
    p = np.asarray(pos, dtype=float)
    v = np.hypot(*np.diff(p, axis=0).T) / np.diff(np.asarray(times, dtype=float))
    if np.any(v > MAX_SPEED):
        k = int(np.argmax(v > MAX_SPEED))
        t.fail("positions", f"positions[{k}] to positions[{k + 1}] is {v[k]:.4g} m/s, faster than the plausible "
                            f"{MAX_SPEED:g} m/s")


def read_track(t: Table, base: Path):
    """(times, positions, source) of a replay behaviour, from an ETH/UCY file or inline."""
    if t.has("times") or t.has("positions"):
        times = t.take("times", "floats")
        pos = t.take("positions", "points")
        if len(times) != len(pos):
            t.fail("positions", f"has {len(pos)} points but times has {len(times)}")
        if len(times) < 2 or np.any(np.diff(times) <= 0):
            t.fail("times", "must be at least two strictly increasing times (s)")
        _check_speeds(t, times, pos)
        return times, pos, t.take("source", "str", "inline")
    fname = t.take("file", "str")
    ped = t.take("pedestrian", "int")
    step = t.take("time_step", "float", default_step(fname), positive,
                  "must be positive (s per frame_step frame ids)")
    frame_step = t.take("frame_step", "int", 10, positive, "must be a positive number of frame ids")
    start_frame = t.take("start_frame", "float", None)
    origin = t.take("origin", "vec2", (0.0, 0.0))
    path = Path(fname) if Path(fname).is_absolute() else base / fname
    if not path.exists():
        t.fail("file", f"{path}: no such file (a relative path is read from the scenario file's folder)")
    try:
        rows = read_ethucy(path, step / frame_step)
    except RecordingError as exc:
        t.fail("file", str(exc))
    frames, xy = rows.pedestrian(ped)
    if len(frames) < 2:
        have = rows.pedestrian_ids().astype(int)
        t.fail("pedestrian", f"pedestrian {ped} has {len(frames)} rows in {path} (ids there: "
                             f"{', '.join(map(str, have[:20]))}{' ...' if len(have) > 20 else ''})")
    f0 = float(frames[0]) if start_frame is None else start_frame
    times = (frames - f0) * step / frame_step
    pos = xy - np.asarray(origin)
    return (tuple(times.tolist()), tuple(map(tuple, pos.tolist())),
            f"{fname} pedestrian {ped} ({step:g} s per {frame_step} frames)")


def read_behaviour(t: Table, base: Path) -> BehaviourConfig:
    kind = t.take("kind", "str", REQUIRED, choices=BEHAVIOUR_KINDS)
    if kind == "goal":
        b = BehaviourConfig(kind, goal=t.take("goal", "vec2"),
                            heading_noise=t.take("heading_noise", "float", 0.0, nonneg, "must be non-negative (rad)"),
                            noise_dt=t.take("noise_dt", "float", 0.1, positive, "must be positive (s)"),
                            then=t.take("then", "str", "stand", choices=("stand", "wander")),
                            turn_noise=t.take("turn_noise", "float", 0.5, nonneg, "must be non-negative"))
    elif kind == "waypoints":
        b = BehaviourConfig(kind, waypoints=t.take("waypoints", "points"), loop=t.take("loop", "bool", False))
    elif kind == "wander":
        b = BehaviourConfig(kind, turn_noise=t.take("turn_noise", "float", 0.5, nonneg,
                                                    "must be non-negative (rad/sqrt(s))"),
                            noise_dt=t.take("noise_dt", "float", 0.1, positive, "must be positive (s)"))
    elif kind == "stand":
        b = BehaviourConfig(kind)
    else:
        times, pos, src = read_track(t, base)
        b = BehaviourConfig(kind, track_times=tuple(times), track_positions=tuple(pos), source=src)
    t.done()
    return b


def read_human(t: Table, i: int, world: World, base: Path) -> HumanConfig:
    """One `[[humans]]` table (index i) as a HumanConfig, positions checked against the world."""
    name = t.take("name", "str", f"h{i}")
    speed = t.take("speed", "float", 0.6, positive, "must be positive (m/s)")
    radius = t.take("radius", "float", 0.2, nonneg, "must be non-negative (m)")
    bt = t.table("behaviour", required=True)
    is_replay = bt.data.get("kind") == "replay"
    start = t.take("start", "vec2", None if is_replay else REQUIRED)
    behaviour = read_behaviour(bt, base)
    if is_replay:
        if start is not None:
            t.fail("start", "a replayed person starts where the track does; remove start")
        start = tuple(np.interp(0.0, behaviour.track_times, np.array(behaviour.track_positions)[:, k])
                      for k in range(2))
    else:
        check_free(t, "start", start, radius, world, "the human start")
    if behaviour.kind == "goal":
        check_free(bt, "goal", behaviour.goal, 0.0, world, "the human goal")
    for k, w in enumerate(behaviour.waypoints):
        check_free(bt, f"waypoints[{k}]", w, 0.0, world, "the waypoint")
    model = read_model(t.table("model", required=True), speed)
    t.done()
    return HumanConfig(name, tuple(float(v) for v in start), speed, radius, behaviour, model)
