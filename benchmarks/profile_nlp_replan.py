"""Where the NLP planner's replan time goes, in cached recorded-benchmark episodes (issue 11).

Runs the `[[recorded]]` windows of `--scenes` (`--windows` per scene, `predictor.bafrs.cache = true`, episodes
of `--duration` s) in this process with the NLP planner of before and of after (the `[planner.nlp]` settings
`bench_sweep.PLANNER_BEFORE` / `PLANNER_AFTER`, the compiled core only when it is in the cache or `--compile`),
after one untimed warm-up episode, and reports per attempt kind (warm, cold, cold_slow, turn) the calls per
replan, IPOPT solves and iterations, and the CPU time of the solves; and per episode the CPU time of the
planner's construction, of the distance grids (`_prepare`), of the IPOPT solves, of the rest of the plan call
(guesses, the exact checks, the braking / evasive / exit plans) and of the rest of the episode (predictions,
simulation). CPU times are `time.process_time`.

    python benchmarks/profile_nlp_replan.py [--scenes students001 crowds_zara02] [--windows 3] [--duration 12]
                                            [--compile] [--json]
"""
from __future__ import annotations

import collections
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit, parser


def profile(scenarios, nlp_options: dict) -> tuple[list, dict]:
    """Run the scenarios with the NLP planner and `nlp_options`; (per-attempt rows, per-episode CPU split)."""
    from safeplan.planners import nlp, nlp_solver
    from safeplan.scenario import scenario_from_dict
    from safeplan.simulate import simulate

    stats = collections.defaultdict(lambda: {"calls": 0, "solves": 0, "iterations": 0, "solve_cpu_s": 0.0})
    cpu = collections.Counter()
    current: list = []
    solve, attempt, prepare, plan, build = (nlp_solver.BufferedSolver.solve, nlp.NLPPlanner._attempt,
                                            nlp.NLPPlanner._prepare, nlp.NLPPlanner.plan, nlp.NLPPlanner._build)

    def timed_solve(self, **args):
        c = time.process_time()
        out, st = solve(self, **args)
        current.append((int(st.get("iter_count", 0)), time.process_time() - c))
        return out, st

    def timed_attempt(self, problem, times, name, ctx):
        n0 = len(current)
        result = attempt(self, problem, times, name, ctx)
        s = stats[name]
        s["calls"] += 1
        for it, c in current[n0:]:
            s["solves"] += 1
            s["iterations"] += it
            s["solve_cpu_s"] += c
        return result

    def timed(fn, key):
        def wrapper(self, *a, **k):
            c = time.process_time()
            try:
                return fn(self, *a, **k)
            finally:
                cpu[key] += time.process_time() - c
        return wrapper

    nlp_solver.BufferedSolver.solve = timed_solve
    nlp.NLPPlanner._attempt = timed_attempt
    nlp.NLPPlanner._prepare = timed(prepare, "grids")
    nlp.NLPPlanner.plan = timed(plan, "plan")
    nlp.NLPPlanner._build = timed(build, "build")
    replans = 0
    try:
        nlp_solver.clear_shared()
        for k, data in enumerate(scenarios):
            sc = scenario_from_dict({**data, "planner": {**data.get("planner", {}), "nlp": {
                **data.get("planner", {}).get("nlp", {}), **nlp_options}}})
            if k == 0:              # warm-up: Numba, the tables, the shared solvers; not counted
                simulate(sc, "bafrs", "nlp", keep_occupancies=False)
                stats.clear()
                cpu.clear()
                current.clear()
                continue
            c = time.process_time()
            ep = simulate(sc, "bafrs", "nlp", keep_occupancies=False)
            cpu["episode"] += time.process_time() - c
            replans += len(ep.steps)
    finally:
        (nlp_solver.BufferedSolver.solve, nlp.NLPPlanner._attempt, nlp.NLPPlanner._prepare, nlp.NLPPlanner.plan,
         nlp.NLPPlanner._build) = solve, attempt, prepare, plan, build
    n = len(scenarios) - 1
    rows = [{"attempt": name, "calls_per_replan": s["calls"] / replans, "solves": s["solves"],
             "iterations": s["iterations"], "iterations_per_solve": s["iterations"] / max(s["solves"], 1),
             "solve_cpu_s": s["solve_cpu_s"], "ms_per_iteration": 1e3 * s["solve_cpu_s"] / max(s["iterations"], 1)}
            for name, s in stats.items()]
    solves = sum(s["solve_cpu_s"] for s in stats.values())
    split = {"replans_per_episode": replans / n, "episode_cpu_s": cpu["episode"] / n,
             "planner_build_cpu_s": cpu["build"] / n, "grids_cpu_s": cpu["grids"] / n, "ipopt_cpu_s": solves / n,
             "plan_rest_cpu_s": (cpu["plan"] - cpu["grids"] - solves) / n,
             "outside_plan_cpu_s": (cpu["episode"] - cpu["plan"] - cpu["build"]) / n}
    return rows, split


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--scenes", nargs="+", default=["students001", "crowds_zara02"])
    p.add_argument("--windows", type=int, default=3)
    p.add_argument("--duration", type=float, default=12.0)
    p.add_argument("--compile", action="store_true", help="compile the core functions if they are not cached")
    args = p.parse_args()
    from bench_sweep import PLANNER_AFTER, PLANNER_BEFORE

    from safeplan.planners import nlp_compiled
    from safeplan.recorded import window_scenarios
    scenarios = []
    for w in window_scenarios(scenes=args.scenes, windows=args.windows, duration=args.duration):
        data = dict(w.data)
        data["predictor"] = {**data.get("predictor", {}), "bafrs": {**data.get("predictor", {}).get("bafrs", {}),
                                                                    "cache": True}}
        scenarios.append(data)
    scenarios = scenarios[:1] + scenarios        # the first one twice: its first run is the warm-up only
    after = dict(PLANNER_AFTER)
    if not args.compile:
        cached = nlp_compiled.cache_folder().is_dir() and any(nlp_compiled.cache_folder().glob("*.so"))
        after["compiled"] = bool(cached)
    rows, splits = [], []
    for label, opts in (("before", PLANNER_BEFORE), ("after", after)):
        r, split = profile(scenarios, opts)
        rows += [{"planner": label, **x} for x in sorted(r, key=lambda x: x["attempt"])]
        splits.append({"planner": label, **split})
    meta = {"scenes": "+".join(args.scenes), "windows_per_scene": args.windows, "episodes": len(scenarios) - 1,
            "duration_s": args.duration, "planner_after": after, "load_1min": round(os.getloadavg()[0], 2)}
    emit("NLP attempts per kind (cached recorded episodes)", rows, args.json, meta=meta)
    emit("CPU per episode (s)", splits, args.json, meta=meta)
    return 0


if __name__ == "__main__":
    sys.exit(main())
