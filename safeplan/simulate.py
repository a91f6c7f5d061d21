"""The closed loop: `simulate(scenario, predictor=..., planner=...) -> Episode`.

Each person is followed by one `reach.OnlinePredictor` (built by `safeplan.factory.online_predictors`: the
scenario's model, prior, gamma and predictor, or its calibration file). Every `planner.replan` seconds (a step,
at t_k = k replan):
1. observe: the robot measures every present person's position every `run.sense_dt` seconds since the last step
   (`online.observe(t, position)`, or None while the person is absent); the heading of each observed
   displacement (atan2; none for a displacement under 1 cm) updates that person's belief with
   `reach.BeliefTracker` (dP/dt = gamma (P+ - P) over the observation's duration);
2. predict: for each person present and within `run.sensing_range`, `online.predict(horizon)` -> `reach.Occupancy`
   at t_k + [0, step, ..., horizon], with horizon = min(predictor.horizon (for this planner kind), the planner's
   horizon) (predictions never look further than the plan); each set is intersected with the disk of radius
   r0 + v (t - t_k), v the model's speed (`predictor.clip_to_reach`), and grown by a calibration's margins;
3. plan: `planner.plan(robot state, goal, static obstacles, occupancies, t0=t_k)`, each occupancy grown by
   the person's radius (the predictors predict the person's centre; the planner keeps its own radius and
   margins away from the person's body);
4. execute the plan's controls with the exact Dubins model until t_{k+1} (logged every robot dt and at every
   plan time), and check the robot disk against every person's disk in continuous time over that stretch
   (`metrics.first_time_within` on a grid of at most `CONTACT_STEP` s, where the robot's arc lies within
   1e-6 m of its chords, so the contact time found is the true one to well within the metrics' contact slack
   and a log stopped there scores as a collision).
The episode ends when the robot centre comes within goal_tolerance of the goal, at run.duration, or at the first
collision if run.stop_on_collision. Planning and prediction take no simulated time (their wall times are logged).
"""
from __future__ import annotations

import math
import time

import numpy as np

import reach
from reach import clip_to_reach, reach_disk  # re-exported: the exact full-FRS disk lives in reach

from .agents import make_agents
from .episode import Episode
from .episode_steps import HumanStep, Step
from .factory import PREDICTOR_DEFAULTS, build_planner, build_predictor, online_predictors, planner_kind
from .metrics import first_time_within
from .robot import execute_plan, truncate_log
from .scenario import Scenario, load_scenario

#: Seconds between the times at which the robot's exact arc is compared with a person's track when checking
#: contact (a chord of 1 ms at 1 m/s and 1.1 rad/s is within 1.4e-7 m of its arc).
CONTACT_STEP = 0.001

__all__ = ["simulate", "build_predictor", "build_planner", "PREDICTOR_DEFAULTS", "reach_disk", "clip_to_reach"]

def _as_scenario(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, dict):
        from .scenario import scenario_from_dict
        return scenario_from_dict(scenario)
    return load_scenario(scenario)


def simulate(scenario, predictor=None, planner=None, *, seed: int | None = None, duration: float | None = None,
             progress: bool = False, keep_occupancies: bool = True, callback=None) -> Episode:
    """Run one closed-loop episode (see the module docstring) and return its full log.

    Parameters
    ----------
    scenario : safeplan.scenario.Scenario or str or os.PathLike or dict
        A `Scenario`, a path to a scenario file or a shipped scenario's name, or a dict in the file layout.
    predictor : None or str or object or list or callable, optional
        None (the scenario's kind), "bafrs" | "bayes" | "frs", a predictor object (used for every person), a
        list with one per person, or a factory f(human_config, model) -> predictor. With None or a kind, a
        calibration file named by the scenario decides the predictor (`online_predictors`).
    planner : None or str or object, optional
        None (the scenario's kind), "nlp" | "spline", or a planner object (`plan(state, goal, obstacles,
        humans, t0) -> Plan`).
    seed : int or None, optional
        Overrides the scenario's run.seed.
    duration : float or None, optional
        Overrides the scenario's run.duration (s).
    progress : bool, optional
        Show a tqdm progress bar over the steps (default False).
    keep_occupancies : bool, optional
        Store the predicted sets in the log (default True).
    callback : callable or None, optional
        Called as callback(step, {"times": robot times so far (s), "states": robot states so far}) after every
        step (for live plots).

    Returns
    -------
    Episode
        The log: robot trajectory, the people's true paths, one `Step` per replan and the outcome
        (end_reason "goal", "timeout" or "collision").

    Raises
    ------
    ScenarioError
        For a scenario that cannot be loaded or a bad predictor or planner setting, naming the file and key.
    SafeplanError
        For a `predictor` argument of the wrong kind or length.
    """
    sc = _as_scenario(scenario).with_options(seed=seed, duration=duration)
    run, pcfg = sc.run, sc.predictor
    car = sc.robot.car()
    pred_kind, people = online_predictors(sc, predictor)
    if planner is None or isinstance(planner, str):
        plan_kind = planner or sc.planner.kind
        planner_obj = build_planner(sc, plan_kind)
    else:
        planner_obj = planner
        plan_kind = planner_kind(planner)
    if hasattr(planner_obj, "reset"):
        planner_obj.reset()
    replan = sc.planner.replan
    # predictions never look further ahead than the planner does
    pred_horizon = min(pcfg.horizon_for(plan_kind), float(getattr(planner_obj, "horizon", pcfg.horizon)))
    horizon_extra = max(pcfg.horizon, sc.planner.horizon)
    t_log_end = run.duration + horizon_extra
    agents = make_agents(sc.humans, sc.world, t_log_end + 1.0, run.seed)
    obstacles = sc.world.geometries()
    goal = np.asarray(sc.robot.goal, dtype=float)

    state = sc.robot.initial_state
    times, states, controls = [0.0], [state.copy()], []
    steps: list[Step] = []
    collisions: list[dict] = []
    collided = set()
    end_reason, t_goal = "timeout", None
    n_steps = int(math.ceil(run.duration / replan - 1e-9))
    wall0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=n_steps, desc=f"{sc.name} {pred_kind}+{plan_kind}", unit="step", leave=False)
    try:
        for k in range(n_steps):
            t = k * replan
            t_next = min((k + 1) * replan, run.duration)
            hsteps = []
            occs = []
            for human, online, agent in zip(sc.humans, people, agents):
                hs = _observe_and_predict(online, agent, t, run, state, pred_horizon)
                hsteps.append(hs)
                if hs.occupancy is not None:
                    # the predictions are of the person's centre; the planner avoids the person's body
                    rho = human.radius
                    occs.append(hs.occupancy.buffer(rho) if rho > 0 else hs.occupancy)
            t0 = time.perf_counter()
            plan = planner_obj.plan(state, goal, obstacles=obstacles, humans=occs, t0=t)
            plan_time = time.perf_counter() - t0
            if not keep_occupancies:
                for hs in hsteps:
                    hs.occupancy = None
            steps.append(Step(t, state.tolist(), hsteps, _plan_summary(plan), plan_time))
            # execute until the next replan
            seg_t, seg_x, seg_u = execute_plan(car, state, plan, t, t_next)
            i0 = len(times) - 1
            times.extend(seg_t[1:])
            states.extend(seg_x[1:])
            controls.extend(seg_u)
            state = seg_x[-1].copy()
            # goal and collisions on this stretch (continuous time)
            T = np.asarray(times[i0:])
            X = np.asarray(states[i0:])
            U = np.asarray(controls[i0:])
            tg = first_time_within(T, X, U, T, np.repeat(goal[None], len(T), 0), sc.robot.goal_tolerance)
            if tg is not None and k == 0 and tg <= 0.0:
                tg = 0.0
            t_stop = None
            for i, agent in enumerate(agents):
                ht = np.unique(np.concatenate([agent.times[(agent.times > T[0]) & (agent.times < T[-1])],
                                               np.arange(T[0], T[-1], CONTACT_STEP), [T[0], T[-1]]]))
                hit = first_time_within(T, X, U, ht, agent.position_at(ht), car.radius + agent.radius,
                                        human_active=agent.active(ht))
                if hit is not None and i not in collided and (tg is None or hit <= tg):
                    collided.add(i)
                    collisions.append({"human": agent.name, "index": i, "time": hit})
                    if run.stop_on_collision:
                        t_stop = hit if t_stop is None else min(t_stop, hit)
                elif hit is None:
                    collided.discard(i)   # a new contact later counts as a new collision
            if bar is not None:
                bar.update(1)
            if callback is not None:
                callback(steps[-1], {"times": times, "states": states})
            if tg is not None and (t_stop is None or tg <= t_stop):
                t_goal, end_reason = tg, "goal"
                truncate_log(times, states, controls, tg, i0)
                break
            if t_stop is not None:
                end_reason = "collision"
                truncate_log(times, states, controls, t_stop, i0)
                break
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - wall0
    end_time = float(times[-1])
    # the people's true paths, through the end of the last prediction
    t_h_end = (steps[-1].t if steps else 0.0) + pred_horizon
    t_h_end = max(t_h_end, end_time)
    knots = [a.times[(a.times > 0) & (a.times < t_h_end)] for a in agents]
    grid = np.unique(np.concatenate([np.asarray(times)] + knots + [[0.0, t_h_end]]))
    hpos = np.array([a.position_at(grid) for a in agents]).reshape(len(agents), len(grid), 2)
    hact = np.array([a.active(grid) for a in agents]).reshape(len(agents), len(grid))
    outcome = {"end_reason": end_reason, "end_time": end_time, "time_to_goal": t_goal, "collisions": collisions,
               "wall_time": wall}
    info = {"predictor_repr": [repr(p.predictor) for p in people][:1], "planner_repr": repr(planner_obj)[:200],
            "numpy": np.__version__}
    return Episode(scenario=sc.to_dict(), predictor=pred_kind, planner=plan_kind, seed=run.seed,
                   times=np.asarray(times), states=np.asarray(states), controls=np.asarray(controls).reshape(-1, 2),
                   human_names=[h.name for h in sc.humans], human_radii=np.array([h.radius for h in sc.humans]),
                   human_times=grid, human_positions=hpos, human_active=hact, steps=steps, outcome=outcome,
                   info=info)


def _observe_and_predict(online: reach.OnlinePredictor, agent, t: float, run, robot_state,
                         horizon: float) -> HumanStep:
    """Bring one person's online predictor up to time t with the observations since the last step (every
    run.sense_dt, ending exactly at t; the person is unseen while not active), then predict if in range."""
    if online.time is None:
        obs_t = [t]
    else:
        n = max(1, int(math.ceil((t - online.time) / run.sense_dt - 1e-9)))
        obs_t = list(online.time + (t - online.time) * np.arange(1, n + 1) / n)
        obs_t[-1] = t
    for to in obs_t:
        online.observe(to, agent.position_at(to) if agent.active(to) else None)
    hs = HumanStep()
    if online.position is None:
        return hs
    pos = online.position
    hs.observed = [float(pos[0]), float(pos[1])]
    hs.belief = online.belief.tolist()
    if float(np.hypot(*(pos - robot_state[:2]))) > run.sensing_range:
        return hs
    t0 = time.perf_counter()
    hs.occupancy = online.predict(horizon)
    hs.predict_time = time.perf_counter() - t0
    hs.timing = dict(online.last_timing)
    return hs


def _plan_summary(plan) -> dict:
    d = plan.to_dict() if hasattr(plan, "to_dict") else {}
    d.setdefault("status", str(getattr(plan, "status", "")))
    d["status"] = str(d["status"])
    return d
