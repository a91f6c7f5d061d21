"""Benchmark of the two planners (issue 5) on one receding-horizon scenario.

Scenario: the robot (DubinsCar defaults) drives from (0, 0) heading east to (5, 0.6) past three static
polygons (two boxes and a triangle) while a person walks north across its way at 0.5 m/s; at every step the
person's prediction is a fresh `reach.Occupancy` (a disk around the predicted position growing from 0.3 m at
0.1 m/s, 31 slices 0.1 s apart over 3 s), as a predictor would hand over. Horizon 3 s, dt 0.1 s (N = 30),
one replan every 0.1 s.

- warm: the receding horizon itself (the NLP reuses its previous solution; the spline planner its caches);
- cold: the same states and predictions, each solved right after `planner.reset()` (no warm start, no
  cached grids).
Reported per planner and mode over the steps (default 30, the first one excluded from the warm figures):
median and 90th-percentile wall time of the whole `plan` call, median CPU time of the process, median
iterations (IPOPT iterations; candidates scored for the spline planner), and how many steps gave an ok plan
(status "ok" or "fallback", verified by the exact check). The first call of a fresh process (Numba cache
loading, CasADi set-up) is reported apart. Targets: NLP warm <= 15 ms and cold <= 60 ms, spline planner
<= 30 ms for about 5000 candidates.

Before / after, in the same run (issue 10 item 16, issue 12 item 5): "before" is each planner with
turn_first=False, evasive=False (no turn attempt, braking when nothing passes), "after" the defaults. Two more
tables, each query solved `--repeats` times by a fresh-cache planner (median wall and CPU time):
- goal behind: from (3, 0) heading west at 0.3 m/s to (5, 0), (5, 0.5), (100, 0) in free space; reported
  with the status and the distance to the goal at the end of the plan (start: 2.0, 2.06, 97.0 m);
- no plan to the goal: a person 1.5 m ahead walking at the standing robot at 0.5 m/s (goal behind the
  person), and a set 0.8 m to the side closing in at 0.4 m/s (goal behind it); reported with the status and
  the plan's minimum clearance over the horizon (negative: it overlaps a predicted set).

With `--recorded SCENES` (comma-separated ETH/UCY scene names, or "all"): closed-loop episodes of the first
recorded window of each scene (`safeplan.recorded.window_scenarios`, NLP planner, people replayed), for four
variants: braking or turn + evasive, each with 1.5 s and 3 s predictions. Reported per window and in total:
replans whose plan was braking or infeasible (the robot freezing), evasive plans, collisions (with the status
of the plan in force and the robot's speed then) and how the episode ended. Slow: about a minute per episode.

    python benchmarks/bench_planners.py [--json] [--steps 30] [--horizon 3.0] [--repeats 5] [--recorded all]
"""
from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs  # noqa: E402

from shapely import affinity  # noqa: E402
from shapely.geometry import Polygon, box  # noqa: E402

from reach import Occupancy  # noqa: E402
from safeplan import DubinsCar, NLPPlanner, SplinePlanner  # noqa: E402

OBSTACLES = [box(1.2, 0.9, 1.9, 1.6), box(2.4, -1.4, 3.0, -0.6), Polygon([(3.6, 1.0), (4.4, 1.2), (3.9, 1.9)])]
GOAL = np.array([5.0, 0.6])


def person(t0: float, horizon: float) -> Occupancy:
    """The prediction at t0 of a person walking north at 0.5 m/s from (2.2, -1.8) at t = 0 (across the robot's
    way): a disk around the predicted position growing from 0.3 m at 0.1 m/s, every 0.1 s over the horizon."""
    times = t0 + np.arange(0.0, horizon + 1e-9, 0.1)
    centres = np.array([2.2, -1.8]) + np.outer(times, [0.0, 0.5])
    return Occupancy.from_disks(times, centres, 0.3 + 0.1 * (times - t0))


def run(planner, steps: int, dt: float, horizon: float):
    """Receding horizon; returns per-step records for the warm run and the cold re-solves of the same queries."""
    state = np.array([0.0, 0.0, 0.0, 0.0])
    warm, cold = [], []
    planner.reset()
    queries = []
    for k in range(steps):
        t = k * dt
        occ = person(t, horizon)
        c0, w0 = time.process_time(), time.perf_counter()
        plan = planner.plan(state, GOAL, OBSTACLES, [occ], t0=t)
        warm.append((time.perf_counter() - w0, time.process_time() - c0, plan))
        queries.append((state.copy(), t))
        state = np.r_[plan.state_at(t + dt), plan.control_at(t + dt - 1e-9)[0]]
    for state, t in queries:
        occ = person(t, horizon)
        planner.reset()
        c0, w0 = time.process_time(), time.perf_counter()
        plan = planner.plan(state, GOAL, OBSTACLES, [occ], t0=t)
        cold.append((time.perf_counter() - w0, time.process_time() - c0, plan))
    return warm, cold


def summary(name: str, mode: str, records) -> dict:
    wall = [r[0] * 1e3 for r in records]
    cpu = [r[1] * 1e3 for r in records]
    plans = [r[2] for r in records]
    statuses = {}
    for p in plans:
        statuses[str(p.status)] = statuses.get(str(p.status), 0) + 1
    row = {"planner": name, "mode": mode, "steps": len(records),
           "wall_ms_median": statistics.median(wall), "wall_ms_p90": float(np.percentile(wall, 90)),
           "cpu_ms_median": statistics.median(cpu), "iterations_median": statistics.median(p.iterations for p in plans),
           "ok": sum(p.ok for p in plans), "statuses": " ".join(f"{k}:{v}" for k, v in sorted(statuses.items())),
           "min_clearance_m": min(p.clearance for p in plans)}
    grid = [p.diagnostics.get("grid_time", np.nan) * 1e3 for p in plans]
    check = [p.diagnostics.get("check_time", np.nan) * 1e3 for p in plans]
    row["grids_ms_median"] = float(np.nanmedian(grid))
    row["check_ms_median"] = float(np.nanmedian(check))
    if name.startswith("spline"):
        row["candidates_median"] = statistics.median(p.diagnostics.get("candidates", 0) for p in plans)
    return row


VARIANTS = {"before": dict(turn_first=False, evasive=False), "after": {}}


def hard_queries(horizon: float) -> dict:
    """name -> (state, goal, obstacles, humans) of the goal-behind and no-plan-to-the-goal situations."""
    times = np.arange(0.0, horizon + 1e-9, 0.1)
    walker = Occupancy.from_disks(times, np.column_stack([1.5 - 0.5 * times, np.zeros_like(times)]), 0.3)
    closing = Occupancy(times, [affinity.translate(box(1.0, -3.0, 1.3, 3.0), -0.4 * t, 0.0) for t in times])
    behind = [3.0, 0.0, np.pi, 0.3]
    return {"behind (5, 0)": (behind, (5.0, 0.0), [], []), "behind (5, 0.5)": (behind, (5.0, 0.5), [], []),
            "behind (100, 0)": (behind, (100.0, 0.0), [], []),
            "person walks at robot": ([0.0, 0.0, 0.0, 0.0], (4.0, 0.0), [], [walker]),
            "set closes in": ([0.0, 0.0, np.pi / 2, 0.0], (4.0, 0.0), [], [closing])}


def run_hard(name: str, variant: str, planner, query, repeats: int) -> dict:
    """Median wall and CPU time (ms) of `repeats` cold solves of one query, with the last plan's outcome."""
    state, goal, obstacles, humans = query
    wall, cpu = [], []
    for _ in range(repeats):
        planner.reset()
        c0, w0 = time.process_time(), time.perf_counter()
        plan = planner.plan(state, goal, obstacles, humans)
        wall.append((time.perf_counter() - w0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return {"planner": planner.name, "variant": variant, "query": name, "status": str(plan.status),
            "wall_ms_median": statistics.median(wall), "cpu_ms_median": statistics.median(cpu),
            "end_to_goal_m": float(np.hypot(*(plan.states[-1, :2] - np.asarray(goal)))),
            "clearance_m": plan.clearance, "attempt": plan.diagnostics.get("attempt",
                                                                          plan.diagnostics.get("evasive", {})
                                                                          .get("choice", ""))}


RECORDED_VARIANTS = (("braking, 1.5 s sets", VARIANTS["before"], 1.5), ("braking, 3 s sets", VARIANTS["before"], 3.0),
                     ("turn + evasive, 1.5 s sets", VARIANTS["after"], 1.5),
                     ("turn + evasive, 3 s sets", VARIANTS["after"], 3.0))


def run_recorded(scenes) -> tuple[list, list]:
    """Per-episode rows and per-variant totals of the recorded windows (module docstring)."""
    import copy

    from safeplan.recorded import window_scenarios
    from safeplan.simulate import simulate
    rows = []
    for window in window_scenarios(scenes=scenes, windows=1):
        for label, options, pred_horizon in RECORDED_VARIANTS:
            data = copy.deepcopy(window.data)
            data["predictor"]["horizon"] = pred_horizon
            r, p = data["robot"], data["planner"]
            car = DubinsCar(v_max=r["v_max"], omega_max=r["omega_max"], radius=r["radius"])
            episode = simulate(data, planner=NLPPlanner(car, horizon=p["horizon"], dt=p["dt"], **options))
            statuses = [s.plan["status"] for s in episode.steps]
            hits = []
            for c in episode.outcome["collisions"]:
                k = max(i for i, s in enumerate(episode.steps) if s.t <= c["time"])
                v = float(np.interp(c["time"], episode.times[:-1], episode.controls[:, 0]))
                hits.append(f"{c['time']:.1f} s {statuses[k]} v={v:.2f}")
            rows.append({"window": window.label, "variant": label, "replans": len(statuses),
                         "braking_or_infeasible": sum(s in ("braking", "infeasible") for s in statuses),
                         "evasive": statuses.count("evasive"), "end": episode.outcome["end_reason"],
                         "end_s": round(float(episode.outcome["end_time"]), 1), "collisions": "; ".join(hits)})
    totals = []
    for label, _, _ in RECORDED_VARIANTS:
        mine = [r for r in rows if r["variant"] == label]
        n = sum(r["replans"] for r in mine)
        totals.append({"variant": label, "episodes": len(mine), "replans": n,
                       "frozen_share": sum(r["braking_or_infeasible"] for r in mine) / max(n, 1),
                       "evasive_share": sum(r["evasive"] for r in mine) / max(n, 1),
                       "collided": sum(bool(r["collisions"]) for r in mine),
                       "reached_goal": sum(r["end"] == "goal" for r in mine)})
    return rows, totals


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=30, help="replanning steps (at least 21)")
    p.add_argument("--horizon", type=float, default=3.0, help="planning horizon (s)")
    p.add_argument("--recorded", default="", help="also run recorded windows of these scenes (comma-separated, "
                                                  "or 'all'); slow")
    args = p.parse_args(argv)
    steps = max(21, args.steps)
    dt = 0.1
    robot = DubinsCar()
    rows, hard_rows = [], []
    first = {}
    planners = {"nlp": lambda **kw: NLPPlanner(robot, horizon=args.horizon, dt=dt, **kw),
                "spline": lambda **kw: SplinePlanner(robot, horizon=args.horizon, dt=dt, **kw)}
    queries = hard_queries(args.horizon)
    for name, make in planners.items():
        for variant, options in VARIANTS.items():
            t0 = time.perf_counter()
            planner = make(**options)
            build = time.perf_counter() - t0
            if variant == "before":
                t0 = time.perf_counter()
                planner.plan([0, 0, 0, 0], GOAL, OBSTACLES, [person(0.0, args.horizon)])  # first call of the process
                first[name] = {"construct_s": build, "first_plan_s": time.perf_counter() - t0}
            warm, cold = run(planner, steps, dt, args.horizon)
            label = (name if name == "nlp" else f"spline ({len(planner.waypoints)} waypoints)") + f" {variant}"
            rows.append(summary(label, "cold", cold))
            rows.append(summary(label, "warm", warm[1:]))
            for qname, query in queries.items():
                hard_rows.append(run_hard(qname, variant, planner, query, max(1, args.repeats)))
    meta = {"horizon_s": args.horizon, "dt_s": dt, "occupancy_slices": len(person(0.0, args.horizon).times),
            "static_polygons": len(OBSTACLES), "steps": steps, "cpu_count": os.cpu_count(),
            "load_average_1min": round(os.getloadavg()[0], 2)}
    for name, f in first.items():
        meta[f"{name}_construct_s"] = round(f["construct_s"], 3)
        meta[f"{name}_first_plan_s"] = round(f["first_plan_s"], 3)
    recorded, totals = [], []
    if args.recorded:
        recorded, totals = run_recorded(None if args.recorded == "all" else args.recorded.split(","))
    if args.json:
        import json
        json.dump({"benchmark": "planners", "meta": meta, "rows": rows, "hard_rows": hard_rows,
                   "recorded_rows": recorded, "recorded_totals": totals}, sys.stdout, indent=2, default=float)
        print()
        return 0
    emit("planners: receding horizon, one person, three polygons", rows, False, meta)
    print()
    emit("planners: goal behind the robot, and no plan to the goal (cold solves)", hard_rows, False,
         {"repeats": max(1, args.repeats)})
    if recorded:
        print()
        emit("planners: recorded windows (NLP, people replayed)", recorded, False)
        print()
        emit("planners: recorded windows, totals", totals, False)
    write_docs(args, "bench_planners" if args.horizon == 3.0 else f"bench_planners_h{args.horizon:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
