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

    python benchmarks/bench_planners.py [--json] [--steps 30] [--horizon 3.0]
"""
from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs  # noqa: E402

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


def main(argv=None) -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=30, help="replanning steps (at least 21)")
    p.add_argument("--horizon", type=float, default=3.0, help="planning horizon (s)")
    args = p.parse_args(argv)
    steps = max(21, args.steps)
    dt = 0.1
    robot = DubinsCar()
    rows = []
    first = {}
    planners = {"nlp": lambda: NLPPlanner(robot, horizon=args.horizon, dt=dt),
                "spline": lambda: SplinePlanner(robot, horizon=args.horizon, dt=dt)}
    for name, make in planners.items():
        t0 = time.perf_counter()
        planner = make()
        build = time.perf_counter() - t0
        t0 = time.perf_counter()
        planner.plan([0, 0, 0, 0], GOAL, OBSTACLES, [person(0.0, args.horizon)])  # first call of the process
        first[name] = {"construct_s": build, "first_plan_s": time.perf_counter() - t0}
        warm, cold = run(planner, steps, dt, args.horizon)
        label = name if name == "nlp" else f"spline ({len(planner.waypoints)} waypoints)"
        rows.append(summary(label, "cold", cold))
        rows.append(summary(label, "warm", warm[1:]))
    meta = {"horizon_s": args.horizon, "dt_s": dt, "occupancy_slices": len(person(0.0, args.horizon).times),
            "static_polygons": len(OBSTACLES), "steps": steps, "cpu_count": os.cpu_count(),
            "load_average_1min": round(os.getloadavg()[0], 2)}
    for name, f in first.items():
        meta[f"{name}_construct_s"] = round(f["construct_s"], 3)
        meta[f"{name}_first_plan_s"] = round(f["first_plan_s"], 3)
    emit("planners: receding horizon, one person, three polygons", rows, args.json, meta)
    write_docs(args, "bench_planners" if args.horizon == 3.0 else f"bench_planners_h{args.horizon:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
