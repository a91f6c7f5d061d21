"""Speed and accuracy of the reach level-set solver on the growing disk (and a Dubins car).

    python benchmarks/bench_reach.py                 # table of all problems, 5 runs each
    python benchmarks/bench_reach.py --runs 9 --json results.json
    python benchmarks/bench_reach.py --problems disk2d-201 --no-subprocess
    python benchmarks/bench_reach.py --bands none 12 --no-subprocess   # active box and narrow band, same run

Problems (WENO5 + RK3, CFL 0.75, local Lax-Friedrichs, to t = 2 s with 21 output times):
- disk2d-101, disk2d-201: speed 1 m/s from a disk of radius 0.1 m on [-5, 5]^2; the exact set is the disk of
  radius 0.1 + t;
- disk3d-101x101x51: the same with a third, inert axis of 51 points (z in [-1, 1]);
- dubins3d-101x101x51: a Dubins car (1 m/s, 1 rad/s) on (x, y, periodic heading): every axis is active.

Columns: median and min wall time of a solve (warm, in this process), its median CPU time (less sensitive to
other jobs on the machine; the solver runs on one thread below 1e6 cells per box); the first call in a fresh process
(a subprocess with a warm numba cache: interpreter start, `import reach`, the solve), peak memory of a solve
in a fresh process (its peak RSS, VmHWM, and the tracemalloc peak of the solve itself), and accuracy: whether the
default occupancy contains the exact disk at every output time, its largest excess over the exact disk, the
raw zero level set's largest lag behind the exact front (in cells), and the raw set's IoU at t = 2 s.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

T_END = 2.0
N_TIMES = 21
PROBLEMS = ("disk2d-101", "disk2d-201", "disk3d-101x101x51", "dubins3d-101x101x51")


def problem(name):
    """(system, grid, initial values, times, projection dims, exact radius function or None) for a problem name.

    Uses plain numbers only so that peers can rebuild the same problem: see `problem_spec`.
    """
    import reach
    spec = problem_spec(name)
    grid = reach.Grid(spec["lo"], spec["hi"], spec["shape"], periodic=spec["periodic"])
    if spec["system"] == "human":
        system = reach.ConstantSpeedHuman(spec["speed"])
        l0 = grid.ball((0.0, 0.0), spec["r0"], dims=(0, 1))
    else:
        system = reach.DubinsCarSystem(spec["speed"], spec["omega_max"])
        l0 = np.maximum(grid.ball((0.0, 0.0), spec["r0"], dims=(0, 1)), grid.box([-0.3], [0.3], dims=(2,)))
    return system, grid, l0, spec["times"], spec["exact"]


def problem_spec(name):
    times = np.linspace(0.0, T_END, N_TIMES)
    if name.startswith("disk2d-"):
        n = int(name.split("-")[1])
        return dict(system="human", speed=1.0, r0=0.1, lo=(-5.0, -5.0), hi=(5.0, 5.0), shape=(n, n),
                    periodic=(False, False), times=times, exact=lambda t: 0.1 + t)
    if name == "disk3d-101x101x51":
        return dict(system="human", speed=1.0, r0=0.1, lo=(-5.0, -5.0, -1.0), hi=(5.0, 5.0, 1.0),
                    shape=(101, 101, 51), periodic=(False, False, False), times=times, exact=lambda t: 0.1 + t)
    if name == "dubins3d-101x101x51":
        return dict(system="dubins", speed=1.0, omega_max=1.0, r0=0.25, lo=(-5.0, -5.0, -np.pi),
                    hi=(5.0, 5.0, np.pi), shape=(101, 101, 51), periodic=(False, False, True), times=times,
                    exact=None)
    raise SystemExit(f"unknown problem {name!r}; choose from {', '.join(PROBLEMS)}")


def disk_accuracy(grid, times, values, exact, margin):
    """Accuracy of values (T, *grid.shape) against the exact disk radius exact(t), over the (x, y) projection.

    Returns contains (default occupancy with `margin` contains every exact disk), excess_cells (its largest
    Hausdorff excess), lag_cells (largest lag of the raw zero level set behind the exact front), iou_raw
    (raw set at the final time).
    """
    import shapely
    from shapely.geometry import Point

    import reach
    h = float(grid.spacing[0])
    raw = reach.Occupancy.from_values(grid, times, values, dims=(0, 1))
    occ = reach.Occupancy.from_values(grid, times, values, dims=(0, 1), margin=margin)
    c = Point(0.0, 0.0)
    contains, excess, lag = True, 0.0, 0.0
    for k, t in enumerate(times):
        r = exact(t)
        g = occ.sets[k]
        if g.is_empty or not g.contains(c):
            return dict(contains=False, excess_cells=float("nan"), lag_cells=float("nan"), iou_raw=0.0)
        inner = shapely.distance(c, g.boundary)
        xy = shapely.get_coordinates(g.boundary)
        contains &= bool(inner >= r)
        excess = max(excess, float(np.max(np.hypot(xy[:, 0], xy[:, 1])) - r))
        if k > 0:
            lag = max(lag, r - shapely.distance(c, raw.sets[k].boundary))
    disk = Point(0, 0).buffer(exact(times[-1]), quad_segs=256)
    last = raw.sets[-1]
    iou = last.intersection(disk).area / last.union(disk).area
    return dict(contains=contains, excess_cells=excess / h, lag_cells=lag / h, iou_raw=float(iou))


def time_solves(name, runs, mode="set", band=None):
    import reach
    system, grid, l0, times, exact = problem(name)
    settings = reach.Settings(scheme="weno5", integrator="rk3", mode=mode, band=band)
    sol = reach.solve(system, grid, l0, times, settings)  # warm-up (cache load)
    walls, cpus = [], []
    for _ in range(runs):
        t0, c0 = time.perf_counter(), time.process_time()
        sol = reach.solve(system, grid, l0, times, settings)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    out = dict(problem=name, mode=mode, band=band if band is not None else "box", runs=runs, median_s=statistics.median(walls), min_s=min(walls),
               cpu_median_s=statistics.median(cpus),
               steps=sol.stats["steps"], cells_updated=sol.stats["cells_updated"],
               ns_per_cell_stage=1e9 * statistics.median(walls) / max(sol.stats["cells_updated"], 1))
    if exact is not None:
        out.update(disk_accuracy(grid, times, sol.values, exact, reach.default_margin(grid, mode=mode)))
    return out


_CHILD = r"""
import json, resource, sys, time, tracemalloc
def peak_rss_mb():
    # VmHWM: the peak RSS of this process's own address space (ru_maxrss would include the parent's at fork)
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
t0 = time.perf_counter()
sys.path.insert(0, {bench_dir!r})
import reach
import bench_reach as B
t1 = time.perf_counter()
system, grid, l0, times, exact = B.problem({name!r})
settings = reach.Settings(scheme="weno5", integrator="rk3", mode={mode!r})
rss0 = peak_rss_mb()
if {trace}:
    tracemalloc.start()
t2 = time.perf_counter()
sol = reach.solve(system, grid, l0, times, settings)
t3 = time.perf_counter()
peak = tracemalloc.get_traced_memory()[1] / 2**20 if {trace} else None
rss1 = peak_rss_mb()
print(json.dumps(dict(import_s=t1 - t0, first_solve_s=t3 - t2, import_and_solve_s=(t1 - t0) + (t3 - t2),
                      rss_after_import_mb=rss0, rss_peak_mb=rss1, tracemalloc_peak_mb=peak)))
"""


def fresh_process(name, mode="set", trace=False):
    code = _CHILD.format(bench_dir=os.path.dirname(os.path.abspath(__file__)), name=name, mode=mode, trace=trace)
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["process_wall_s"] = wall
    return out


def first_call(name, repeats=3, mode="set"):
    fresh_process(name, mode)  # make sure the numba cache is warm
    rows = [fresh_process(name, mode) for _ in range(repeats)]
    mem = fresh_process(name, mode, trace=True)
    return dict(first_call_s=statistics.median(r["import_and_solve_s"] for r in rows),
                first_call_process_wall_s=statistics.median(r["process_wall_s"] for r in rows),
                import_s=statistics.median(r["import_s"] for r in rows),
                rss_peak_mb=mem["rss_peak_mb"], rss_after_import_mb=mem["rss_after_import_mb"],
                solve_alloc_peak_mb=mem["tracemalloc_peak_mb"])


def machine():
    import numba
    return dict(python=platform.python_version(), numpy=np.__version__, numba=numba.__version__,
                cpus=os.cpu_count(), numba_threads=numba.get_num_threads(),
                threading_layer=os.environ.get("NUMBA_THREADING_LAYER", "default"),
                load_avg=os.getloadavg() if hasattr(os, "getloadavg") else None)


def fmt_table(rows):
    head = ("| problem | mode | band | median s | min s | CPU s | steps | ns/cell-stage | first call s (process) "
            "| peak RSS MB "
            "| solve alloc MB | contains | excess cells | raw lag cells | raw IoU |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        def f(key, spec=".3f"):
            v = r.get(key)
            if v is None or (isinstance(v, float) and np.isnan(v)):
                return "n/a"
            return format(v, spec) if not isinstance(v, bool) else ("yes" if v else "NO")
        first = "n/a" if "first_call_s" not in r else f"{r['first_call_s']:.2f} ({r['first_call_process_wall_s']:.2f})"
        lines.append(f"| {r['problem']} | {r['mode']} | {r.get('band', 'box')} | {f('median_s')} | {f('min_s')} | {f('cpu_median_s')} | "
                     f"{r['steps']} | "
                     f"{f('ns_per_cell_stage', '.1f')} | {first} | {f('rss_peak_mb', '.0f')} | "
                     f"{f('solve_alloc_peak_mb', '.0f')} | {f('contains')} | {f('excess_cells', '.2f')} | "
                     f"{f('lag_cells', '.2f')} | {f('iou_raw', '.4f')} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problems", nargs="+", default=list(PROBLEMS), choices=PROBLEMS)
    ap.add_argument("--modes", nargs="+", default=["set", "tube"], choices=["set", "tube"])
    ap.add_argument("--runs", type=int, default=5, help="timed solves per problem (median reported)")
    ap.add_argument("--bands", nargs="+", default=["none"],
                    help="narrow-band half-widths in cells to run, 'none' for the active box (default: none)")
    ap.add_argument("--no-subprocess", action="store_true", help="skip the fresh-process first-call and memory runs")
    ap.add_argument("--json", nargs="?", const="-", metavar="PATH",
                    help="write the results as JSON to PATH (or to stdout without a path)")
    from _common import add_docs_option, write_docs
    add_docs_option(ap)
    args = ap.parse_args(argv)
    bands = [None if b.lower() == "none" else int(b) for b in args.bands]
    rows = []
    for name in args.problems:
        for mode in args.modes:
            for band in bands:
                row = time_solves(name, args.runs, mode, band)
                if not args.no_subprocess and mode == args.modes[0] and band is None:
                    row.update(first_call(name, mode=mode))
                rows.append(row)
                if args.json != "-":
                    print(f"  {name} {mode} {row['band']}: {row['median_s']:.3f} s", file=sys.stderr)
    result = dict(machine=machine(), settings="weno5 + rk3, cfl 0.75, local LF, t = 0..2 s, 21 output times",
                  rows=rows)
    if args.json == "-":
        print(json.dumps(result, indent=2))
        return 0
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    print(f"machine: {result['machine']}")
    print(fmt_table(rows))
    write_docs(args, "bench_reach", [(result["settings"], fmt_table(rows), result["machine"])])
    return 0


if __name__ == "__main__":
    sys.exit(main())
