"""Sweep throughput: episodes per minute on the local process pool (1 and 2 workers) and on a Dask LocalCluster
of 2 single-threaded worker processes, for the same sweep.

The sweep: the misspecified-goal case, each predictor with each planner, `--seeds` seeds, episodes of
`--duration` seconds (the README sweep's grids: predictions 1.5 s ahead, Bayesian grid 5 cm), one Numba thread
per episode (the LocalCluster's workers are started with OMP/OpenBLAS/Numba at one thread, as a cluster's
workers should be: `OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 dask worker ...`). Each configuration runs the
whole sweep into a fresh folder, `--repeats` times interleaved (the best run is reported: on a shared machine
the others measure the neighbours); the rate is episodes / wall time of `run_sweep`, start-up of the workers
included (the cluster's own start-up is reported separately), and load_before is the 1-minute load average
when the run started; cpu_s_per_episode is the episodes' mean CPU time in their workers, and cores_busy =
their total CPU time / wall: how many cores the workers really got (on a shared machine, fewer than the
workers). The speed-up is against 1 local worker; on 2 idle cores both 2-worker rows should be close to 2x
(less the start-up and the last, longest episode).

With `--recorded` (issue 11): the throughput of a small recorded-benchmark sweep instead, in the same run with
`predictor.bafrs.cache = true` (after: the BA-FRS of every observed-heading person looked up in the symmetry
table) and `false` (before: one direct solve per person per replan): `[[recorded]]` windows of the scenes
`--scenes` (`--windows` per scene, up to 6 people each, episodes of `--duration` s, 12 by default), the BA-FRS
and one planner (`--planner`), on the local pool with 1 and 2 workers. The cache is warm: a temporary
`$SAFEPLAN_CACHE` filled first with every table the windows use (one per model speed; built on 2 processes,
reported as `table_build_wall_s_2proc`, not part of the rates). Rates are episodes per minute of wall time
(best of `--repeats` interleaved runs); the CPU columns are the episodes' own CPU times: cpu_s_per_episode over
all episodes, cpu_s_per_later_episode over all but each worker's first (which also pays the worker's imports and
its loads of Numba's cache and of the tables: what an episode costs in a long sweep). Target: at least 5x the
episodes per minute with the cache.

The NLP planner's settings (issue 11's cheaper replan): each cache setting runs with the planner of before
(`planner_before`: `reuse_solver = false`, `lean_ipopt = false`, `compiled = false`, a fresh NLP per episode
and IPOPT's and CasADi's defaults) and, with the cache on, also with the planner of after (`planner_after`:
the built NLP shared by the episodes of a worker, MUMPS scaling off, and, unless `--no-compiled`, the core
functions as compiled C, compiled before anything is timed). Issue 11's ratio is `speedup_vs_before` = the
rate of (cache on, planner after) over the rate of (cache off, planner before) with the same workers.

    python benchmarks/bench_sweep.py [--seeds 3] [--duration 6] [--repeats 2] [--json]
    python benchmarks/bench_sweep.py --recorded [--scenes students001 crowds_zara02] [--windows 2] [--duration 12]
                                     [--planner nlp] [--repeats 1] [--no-compiled] [--json] [--write-docs]
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit, parser, write_docs

ROOT = Path(__file__).resolve().parents[1]


def bench_sweep(seeds: int, duration: float):
    from safeplan.sweep import sweep_from_dict
    return sweep_from_dict({
        "name": "bench",
        "set": {"run.duration": duration, "predictor.horizon": 1.5, "predictor.r0": 0.15,
                "predictor.bayes.cell": 0.05},
        "scenarios": [{"file": str(ROOT / "scenarios" / "misspecified_goal.toml")}],
        "axes": {"predictor": ["bafrs", "bayes", "frs"], "planner": ["nlp", "spline"], "seeds": seeds},
    }, source="bench_sweep", base=ROOT)


#: The NLP planner's settings of before and after the cheaper replan (`[planner.nlp]` keys).
PLANNER_BEFORE = {"reuse_solver": False, "lean_ipopt": False, "compiled": False}
PLANNER_AFTER = {"reuse_solver": True, "lean_ipopt": True, "compiled": True}


def recorded_sweep(scenes, windows: int, duration: float, planner: str, cache: bool, nlp_options: dict | None = None,
                   label: str = ""):
    """The small recorded-benchmark sweep: `windows` windows of each scene, the BA-FRS (cache on or off), one
    planner (with the NLP planner, `nlp_options` as its `[planner.nlp]` keys)."""
    from safeplan.sweep import sweep_from_dict
    settings = {"predictor.bafrs.cache": cache}
    if planner == "nlp":
        settings.update({f"planner.nlp.{k}": v for k, v in (nlp_options or {}).items()})
    return sweep_from_dict({
        "name": f"bench-recorded-cache-{str(cache).lower()}{label}",
        "set": settings,
        "recorded": [{"scenes": list(scenes), "windows": windows, "duration": duration,
                      "set": {"predictor.r0": 0.2, "run.duration": duration}}],
        "axes": {"predictor": ["bafrs"], "planner": [planner], "seeds": 1},
    }, source="bench_sweep --recorded", base=ROOT)


def recorded_main(args) -> int:
    """The `--recorded` benchmark: cache on vs off, 1 and 2 local workers, warm cache; one table."""
    from reach import cache as rcache
    from safeplan.factory import build_predictor
    from safeplan.recorded import window_scenarios
    from safeplan.scenario import scenario_from_dict
    scenes = args.scenes
    with tempfile.TemporaryDirectory(prefix="bench-sweep-recorded-") as tmp:
        tmp = Path(tmp)
        os.environ["SAFEPLAN_CACHE"] = str(tmp / "cache")       # inherited by the workers
        rcache._MEMORY.clear()
        # fill the cache: every table of the windows (one per model speed), on 2 processes, before anything is timed
        shared: dict = {}
        times = set()
        for w in window_scenarios(scenes=scenes, windows=args.windows, duration=args.duration):
            sc = scenario_from_dict(w.data)
            pc = sc.predictor
            times.add(tuple(pc.times(0.0, min(pc.horizon_for(args.planner), sc.planner.horizon))))
            for h in sc.humans:
                build_predictor(pc, h.model.build(), "bafrs", shared)
        w0 = time.perf_counter()
        for table in shared.values():
            for t in times:
                table.build(list(t), processes=2)
        build_wall = time.perf_counter() - w0
        after = dict(PLANNER_AFTER, compiled=not args.no_compiled)
        if args.planner == "nlp" and after["compiled"]:
            # compile the NLP's core functions into the cache before anything is timed (as the tables are)
            from safeplan.factory import build_planner
            w = window_scenarios(scenes=scenes[:1], windows=1, duration=args.duration)[0]
            sc = scenario_from_dict({**w.data, "planner": {**w.data.get("planner", {}),
                                                           "nlp": {**w.data.get("planner", {}).get("nlp", {}),
                                                                   **after}}})
            c0 = time.perf_counter()
            status = build_planner(sc, "nlp").compiled_status
            compile_wall = time.perf_counter() - c0
            if not status.startswith(("compiled", "loaded")):
                print(f"bench_sweep: {status}; the planner of after runs uncompiled", file=sys.stderr)
        else:
            status, compile_wall = "not asked", 0.0
        variants = {"before": PLANNER_BEFORE, "after": after}
        # (cache, planner settings): cache off with the planner of before (the old path), cache on with both
        runs = [(False, "before"), (True, "before"), (True, "after")] if args.planner == "nlp" else [(False, "before"),
                                                                                                    (True, "before")]
        sweeps = {(cache, pv): recorded_sweep(scenes, args.windows, args.duration, args.planner, cache,
                                              variants[pv], label=f"-planner-{pv}")
                  for cache, pv in runs}
        configs = [(cache, pv, workers) for cache, pv in runs for workers in (1, 2)]
        best: dict = {}
        for rep in range(args.repeats):             # interleaved, so a busy spell hits every configuration
            for cache, pv, workers in configs:
                load = os.getloadavg()[0]
                r = timed(sweeps[(cache, pv)], tmp / f"{cache}-{pv}-{workers}-{rep}", workers=workers)
                r["load_before"] = load
                key = (cache, pv, workers)
                if key not in best or r["episodes_per_min"] > best[key]["episodes_per_min"]:
                    best[key] = r
    rows = []
    for cache, pv, workers in configs:
        r = best[(cache, pv, workers)]
        off = best[(False, "before", workers)]
        rows.append({"bafrs_cache": cache, "planner": pv if args.planner == "nlp" else args.planner,
                     "workers": workers, **r,
                     "speedup_vs_before": r["episodes_per_min"] / off["episodes_per_min"],
                     "cpu_speedup_vs_before": off["cpu_s_per_episode"] / r["cpu_s_per_episode"],
                     "later_cpu_speedup_vs_before": off["cpu_s_per_later_episode"] / r["cpu_s_per_later_episode"]})
    first = next(iter(sweeps.values()))
    emit(f"recorded-benchmark sweep throughput: before (BA-FRS cache off, planner before) vs the cache and the "
         f"planner of after; best of {args.repeats} interleaved runs", rows, args.json,
         meta={"scenes": "+".join(scenes), "windows_per_scene": args.windows, "episodes": len(first),
               "duration_s": args.duration, "predictor": "bafrs", "planner": args.planner, "cores": os.cpu_count(),
               "tables": len(shared), "table_build_wall_s_2proc": round(build_wall, 1),
               "planner_before": json.dumps(PLANNER_BEFORE), "planner_after": json.dumps(after),
               "nlp_compile_wall_s": round(compile_wall, 1), "nlp_compiled_status": status.split(" (")[0]})
    write_docs(args, "bench_sweep_recorded" + ("" if args.planner == "nlp" else f"_{args.planner}"))
    return 0


def timed(sweep, out: Path, **kwargs) -> dict:
    from safeplan.sweep import run_sweep
    t0 = time.perf_counter()
    run = run_sweep(sweep, out, progress=False, summary=False, **kwargs)
    wall = time.perf_counter() - t0
    if run.errors:
        raise SystemExit(f"{run.errors} episodes failed; see {out / 'results.csv'}")
    from safeplan.summary import read_results
    rows = read_results(out)
    cpu = sum(r["cpu_time"] for r in rows)
    # each worker's first episode also pays its imports and loads (Numba's cache, the tables): the later ones
    # are what a long sweep costs per episode
    seen, later = set(), []
    for r in rows:
        if r["worker"] in seen:
            later.append(r["cpu_time"])
        seen.add(r["worker"])
    return {"episodes": run.ran, "wall_s": wall, "episodes_per_min": 60.0 * run.ran / wall,
            "cpu_s_per_episode": cpu / run.ran,
            "cpu_s_per_later_episode": sum(later) / len(later) if later else float("nan"), "cores_busy": cpu / wall}


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3, help="seeds per predictor and planner (6 episodes each)")
    p.add_argument("--duration", type=float, default=None, help="episode length (s); default 6, 12 with --recorded")
    p.add_argument("--recorded", action="store_true",
                   help="a small recorded-benchmark sweep, BA-FRS cache on vs off, instead of the default sweep")
    p.add_argument("--scenes", nargs="+", default=["students001", "crowds_zara02"], help="--recorded: the scenes")
    p.add_argument("--windows", type=int, default=2, help="--recorded: windows per scene")
    p.add_argument("--planner", default="nlp", help="--recorded: the planner")
    p.add_argument("--no-compiled", action="store_true",
                   help="--recorded: the NLP planner of after without compiled core functions")
    p.set_defaults(repeats=None)                   # 2 for the default sweep, 1 with --recorded
    args = p.parse_args()
    if args.recorded:
        args.duration = 12.0 if args.duration is None else args.duration
        args.repeats = 1 if args.repeats is None else args.repeats
        return recorded_main(args)
    args.duration = 6.0 if args.duration is None else args.duration
    args.repeats = 2 if args.repeats is None else args.repeats
    sweep = bench_sweep(args.seeds, args.duration)
    from dask.distributed import LocalCluster

    from safeplan.sweep import thread_env
    configs = [("local pool, 1 worker", {"workers": 1}), ("local pool, 2 workers", {"workers": 2}),
               ("Dask LocalCluster, 2 workers", "dask")]
    best: dict = {}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        for rep in range(args.repeats):             # interleaved, so a busy spell hits every configuration
            for k, (name, how) in enumerate(configs):
                load = os.getloadavg()[0]
                out = tmp / f"{k}-{rep}"
                if how == "dask":
                    t0 = time.perf_counter()
                    with thread_env(1), LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                                     dashboard_address=None) as cluster:
                        start = time.perf_counter() - t0
                        r = timed(sweep, out, scheduler=cluster.scheduler_address)
                    r["cluster_start_s"] = start
                else:
                    r = timed(sweep, out, **how)
                r["load_before"] = load
                if name not in best or r["episodes_per_min"] > best[name]["episodes_per_min"]:
                    best[name] = r
    rows = [{"executor": name, **best[name]} for name, _ in configs]
    base = rows[0]["episodes_per_min"]
    for r in rows:
        r["speedup"] = r["episodes_per_min"] / base
        r.setdefault("cluster_start_s", 0.0)
    emit(f"sweep throughput (misspecified_goal, 3 predictors x 2 planners; best of {args.repeats} interleaved runs)",
         rows, args.json,
         meta={"episodes": len(sweep), "duration_s": args.duration, "cores": os.cpu_count(),
               "threads_per_episode": 1})
    write_docs(args, "bench_sweep")
    return 0


if __name__ == "__main__":
    sys.exit(main())
