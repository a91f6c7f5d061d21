"""A `Scenario` back to a dict in the file's layout (`Scenario.to_dict`), which `scenario_from_dict` reads."""
from __future__ import annotations

import math

from .spec import Obstacle, Scenario


def _geom_to_dict(o: Obstacle) -> dict:
    g = o.geometry
    return {"name": o.name, "polygon": [list(c) for c in list(g.exterior.coords)[:-1]]}


def scenario_to_dict(s: Scenario) -> dict:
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
                          **({"calibration": s.predictor.calibration} if s.predictor.calibration else {}),
                          **{k: dict(v) for k, v in s.predictor.options.items() if v}),
        "planner": dict(kind=s.planner.kind, horizon=s.planner.horizon, dt=s.planner.dt, replan=s.planner.replan,
                        **{k: dict(v) for k, v in s.planner.options.items() if v}),
        "run": run,
    }
