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

    python benchmarks/bench_sweep.py [--seeds 3] [--duration 6] [--repeats 2] [--json]
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit, parser, write_docs  # noqa: E402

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


def timed(sweep, out: Path, **kwargs) -> dict:
    from safeplan.sweep import run_sweep
    t0 = time.perf_counter()
    run = run_sweep(sweep, out, progress=False, summary=False, **kwargs)
    wall = time.perf_counter() - t0
    if run.errors:
        raise SystemExit(f"{run.errors} episodes failed; see {out / 'results.csv'}")
    from safeplan.summary import read_results
    cpu = sum(r["cpu_time"] for r in read_results(out))
    return {"episodes": run.ran, "wall_s": wall, "episodes_per_min": 60.0 * run.ran / wall,
            "cpu_s_per_episode": cpu / run.ran, "cores_busy": cpu / wall}


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3, help="seeds per predictor and planner (6 episodes each)")
    p.add_argument("--duration", type=float, default=6.0, help="episode length (s)")
    p.set_defaults(repeats=2)
    args = p.parse_args()
    sweep = bench_sweep(args.seeds, args.duration)
    from dask.distributed import LocalCluster

    from safeplan.sweep import thread_env
    configs = [("local pool, 1 worker", dict(workers=1)), ("local pool, 2 workers", dict(workers=2)),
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
    emit("sweep throughput (misspecified_goal, 3 predictors x 2 planners; best of %d interleaved runs)"
         % args.repeats, rows, args.json,
         meta={"episodes": len(sweep), "duration_s": args.duration, "cores": os.cpu_count(),
               "threads_per_episode": 1})
    write_docs(args, "bench_sweep")
    return 0


if __name__ == "__main__":
    sys.exit(main())
