"""Benchmark of the prediction analysis (issue 4): t_min / t_max of the belief on the paper's examples.

- The paper's section V example, solved as the 1-D belief problem: RationalIrrationalHuman(sigma=0.1, speed=0.2),
  prior (0.1, 0.9), λ* = rational, δ = 0.3, gamma = 1, target 0.9544 (the target that gives the paper's
  t_min = 3.2 s), on belief grids of 41, 201 (the default) and 801 cells; also with the plain dissipation bound
  (monotone=False), which is stiff; and the closed form.
- The paper's two-goal person (goals (2, 2), (2, -2), sigma pi/4, 0.6 m/s), λ* = goal (2, 2), prior (0.5, 0.5),
  δ = 0.3, target 0.9, horizon 4 s, solved over (x, y, belief) on the default grid (0.2 m, 51 belief cells) and a
  coarse one (0.4 m, 26 belief cells, the test's).

Reports the median wall time and the median CPU time (`time.process_time`, all threads) of whole
`analyze_belief_times` calls (both HJ solves, both sequences), the split of the last call (solve_s: both HJ
solves; paths_s: both sequences), the solver steps of the t_min / t_max solves, and the answers with their error
against the closed form. The joint cases run twice in the same process: with the joint Hamiltonian kernel in use
(`reach.analysis.joint_kernels.joint_hamiltonian`, kernel "after") and with the earlier loop order
(`joint_hamiltonian_before`, kernel "before"). A second table times the two kernels alone: one evaluation of H
over the whole joint grid (both controls) at random costates, median CPU time, and their largest difference. The 1-minute load average before and after goes into
the meta data: on this 2-core machine a busy neighbour slows every parallel Numba kernel call by a scheduler time
slice (measured: 12 ms a call instead of 1-2), so compare runs only at similar load, or use --threads 1.

    python benchmarks/bench_analysis.py [--json] [--repeats 5] [--joint-repeats 3] [--threads N] [--only belief|joint]
"""
from __future__ import annotations

import math
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs  # noqa: E402

import numpy as np  # noqa: E402

import reach  # noqa: E402
from reach.analysis.joint_kernels import joint_hamiltonian, joint_hamiltonian_before  # noqa: E402
from reach.analysis.systems import JointBeliefSystem  # noqa: E402

KERNELS = {"after": joint_hamiltonian, "before": joint_hamiltonian_before}

RATIONAL = reach.RationalIrrationalHuman(sigma=0.1, speed=0.2)
GOALS = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=math.pi / 4)
PAPER_TARGET = 0.9544


def cases():
    yield "belief 1-D, 41 cells", lambda: reach.analyze_belief_times(RATIONAL, (0.1, 0.9), 0, 0.3, PAPER_TARGET,
                                                                     belief_cells=41)
    yield "belief 1-D, 201 cells (default)", lambda: reach.analyze_belief_times(RATIONAL, (0.1, 0.9), 0, 0.3,
                                                                                PAPER_TARGET)
    yield "belief 1-D, 801 cells", lambda: reach.analyze_belief_times(RATIONAL, (0.1, 0.9), 0, 0.3, PAPER_TARGET,
                                                                      belief_cells=801)
    yield "belief 1-D, 201 cells, plain bound", lambda: reach.analyze_belief_times(
        RATIONAL, (0.1, 0.9), 0, 0.3, PAPER_TARGET, monotone=False)
    yield "joint (x,y,b), 0.4 m x 26", lambda: reach.analyze_belief_times(
        GOALS, (0.5, 0.5), 0, 0.3, 0.9, horizon=4.0, cell=0.4, belief_cells=26)
    yield "joint (x,y,b), 0.2 m x 51 (default)", lambda: reach.analyze_belief_times(
        GOALS, (0.5, 0.5), 0, 0.3, 0.9, horizon=4.0)


def timed(fn, repeats: int):
    """One untimed warm-up call, then `repeats` calls: (median wall s, median CPU s, last result)."""
    result = fn()
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), result


def kernel_rows(grids, repeats: int) -> list:
    """The joint Hamiltonian kernels alone on `grids` (the joint cases'): median CPU ms of one max and one min
    evaluation over the whole grid at random costates, and the largest |H_after - H_before| relative to max |H|."""
    rows = []
    for grid in grids:
        system = JointBeliefSystem(GOALS, 0, grid, 0.3)
        p = np.ascontiguousarray(np.random.default_rng(0).standard_normal((3, int(np.prod(grid.shape)))))
        args = (p, np.zeros(3, dtype=np.int64), np.array(grid.shape, dtype=np.int64), grid.shape[1], system.qaxis,
                system.gq, system.ev, system.Lo, system.Dl)
        values = {}
        for kernel in ("before", "after"):
            fn = KERNELS[kernel]

            def both(fn=fn):
                out_max, out_min = np.empty(p.shape[1]), np.empty(p.shape[1])
                fn(*args, True, out_max)
                fn(*args, False, out_min)
                return out_max, out_min

            _, cpu, values[kernel] = timed(both, repeats)
            rows.append({"grid": "x".join(str(n) for n in grid.shape), "headings": system.ev.shape[2],
                         "kernel": kernel, "cpu_ms": 1e3 * cpu, "speed-up": None, "max_rel_diff": None})
        diff = max(float(np.abs(a - b).max()) for a, b in zip(values["before"], values["after"]))
        scale = max(float(np.abs(a).max()) for a in values["before"])
        rows[-1]["speed-up"] = rows[-2]["cpu_ms"] / rows[-1]["cpu_ms"]
        rows[-1]["max_rel_diff"] = diff / scale
    return rows


def main(argv=None):
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--joint-repeats", type=int, default=3, help="timed runs of each joint case")
    p.add_argument("--threads", type=int, default=None, help="Numba threads (default: Numba's own default)")
    p.add_argument("--only", choices=("belief", "joint"), default=None, help="run only the 1-D or the joint cases")
    args = p.parse_args(argv)
    import numba
    if args.threads:
        numba.set_num_threads(args.threads)
    load0 = os.getloadavg()[0]
    rows = []
    joint_grids = []
    cf = reach.belief_time_closed_form(RATIONAL, (0.1, 0.9), 0, 0.3, PAPER_TARGET)
    med, cpu, _ = timed(lambda: reach.belief_time_closed_form(RATIONAL, (0.1, 0.9), 0, 0.3, PAPER_TARGET),
                        args.repeats)
    rows.append({"case": "closed form", "kernel": "-", "grid": "-", "median_s": med, "cpu_s": cpu, "solve_s": None,
                 "paths_s": None, "steps": "-", "t_min_s": cf.t_min, "t_max_s": cf.t_max,
                 "err_min_%": 0.0, "err_max_%": 0.0})
    for name, fn in cases():
        joint = name.startswith("joint")
        if args.only and (args.only == "joint") != joint:
            continue
        for kernel in (("before", "after") if joint else ("-",)):
            JointBeliefSystem.hamiltonian_kernel = staticmethod(KERNELS.get(kernel, joint_hamiltonian))
            try:
                med, cpu, res = timed(fn, args.joint_repeats if joint else args.repeats)
            finally:
                JointBeliefSystem.hamiltonian_kernel = staticmethod(joint_hamiltonian)
            row = {"case": name, "kernel": kernel, "grid": "x".join(str(n) for n in res.grid.shape),
                   "median_s": med, "cpu_s": cpu, "solve_s": res.stats["solve_s"], "paths_s": res.stats["paths_s"],
                   "steps": "/".join(str(s) for s in res.stats["steps"]), "t_min_s": res.t_min,
                   "t_max_s": res.t_max}
            if res.closed_form is not None:
                row["err_min_%"] = 100 * (res.t_min / cf.t_min - 1)
                row["err_max_%"] = 100 * (res.t_max / cf.t_max - 1)
            else:
                row["err_min_%"] = row["err_max_%"] = None
            rows.append(row)
        if joint:
            joint_grids.append(res.grid)
    emit("prediction analysis (t_min / t_max of the belief)", rows, args.json,
         meta={"repeats": args.repeats, "joint_repeats": args.joint_repeats, "cpus": os.cpu_count(),
               "numba_threads": numba.get_num_threads(), "load_before": round(load0, 2),
               "load_after": round(os.getloadavg()[0], 2), "paper_target": PAPER_TARGET})
    if args.only != "belief":
        emit("the joint Hamiltonian kernel alone (one max and one min evaluation over the grid)",
             kernel_rows(joint_grids, max(args.repeats, 5)), args.json, meta={"numba_threads": numba.get_num_threads()})
    write_docs(args, "bench_analysis")


if __name__ == "__main__":
    main()
