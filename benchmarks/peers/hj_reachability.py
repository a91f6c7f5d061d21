"""The bench_reach problems solved with hj_reachability (JAX) and with reach, in one process: times and ratio.

hj_reachability is never a dependency of ours: install it, with reach, in a separate virtual environment:

    python3 -m venv .venv-peer
    .venv-peer/bin/pip install jax jaxlib hj_reachability   # measured with jax 0.10.2, hj_reachability 0.7.0
    .venv-peer/bin/pip install -e .                          # reach itself, from the repository root
    .venv-peer/bin/python benchmarks/peers/hj_reachability.py [--runs 5] [--json out.json] [--write-docs]

Both solvers use WENO5 + TVD-RK3 at CFL 0.75 to t = 2 s with 21 output times, forward, from the same initial
values on the same grid points. hj_reachability's default global Lax-Friedrichs equals the local one here (the
bounds are constant in space for the disk); for the Dubins car its bound is the maximum over the grid. Its
first call compiles with XLA; the times below are of later calls (`block_until_ready`). JAX computes in
float32 unless `--x64` is given (hj_reachability's default; reach always uses float64). reach runs in set
mode (as hj_reachability does). Accuracy is measured with the same code (bench_reach.disk_accuracy): the raw
zero level set's lag behind the exact front, its IoU at t = 2 s, and whether the set buffered by reach's
default margin (one cell) contains the exact disk.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# this file is named like the package it measures: take its own folder off the path before importing that
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != HERE]
sys.path.insert(0, os.path.dirname(HERE))

import bench_reach as B  # noqa: E402

try:
    import jax
    import jax.numpy as jnp
    import hj_reachability as hj
except ImportError as e:  # pragma: no cover - depends on the user's environment
    raise SystemExit(f"hj_reachability is not installed here ({e}); see this file's docstring") from None

import reach  # noqa: E402


class PlanarPoint(hj.ControlAndDisturbanceAffineDynamics):
    """x' = u with |u| <= speed on the first two axes, further axes inert (reach.ConstantSpeedHuman)."""

    def __init__(self, speed, ndim):
        self.ndim = ndim
        super().__init__("max", "min", hj.sets.Ball(jnp.zeros(2), speed), hj.sets.Box(jnp.zeros(1), jnp.zeros(1)))

    def open_loop_dynamics(self, state, time):
        return jnp.zeros(self.ndim)

    def control_jacobian(self, state, time):
        return jnp.eye(self.ndim, 2)

    def disturbance_jacobian(self, state, time):
        return jnp.zeros((self.ndim, 1))


class Dubins(hj.ControlAndDisturbanceAffineDynamics):
    """x' = v cos th, y' = v sin th, th' = w, |w| <= omega_max (reach.DubinsCarSystem)."""

    def __init__(self, speed, omega_max):
        self.speed = speed
        super().__init__("max", "min", hj.sets.Box(jnp.array([-omega_max]), jnp.array([omega_max])),
                         hj.sets.Box(jnp.zeros(1), jnp.zeros(1)))

    def open_loop_dynamics(self, state, time):
        return jnp.array([self.speed * jnp.cos(state[2]), self.speed * jnp.sin(state[2]), 0.0])

    def control_jacobian(self, state, time):
        return jnp.array([[0.0], [0.0], [1.0]])

    def disturbance_jacobian(self, state, time):
        return jnp.zeros((3, 1))


def hj_problem(name):
    spec = B.problem_spec(name)
    periodic = tuple(i for i, p in enumerate(spec["periodic"]) if p)
    grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
        hj.sets.Box(np.array(spec["lo"]), np.array(spec["hi"])), spec["shape"],
        periodic_dims=periodic if periodic else None)
    if spec["system"] == "human":
        dyn = PlanarPoint(spec["speed"], len(spec["shape"]))
    else:
        dyn = Dubins(spec["speed"], spec["omega_max"])
    return grid, dyn, spec


def run(name, runs):
    system, grid, l0, times, exact = B.problem(name)
    hgrid, dyn, spec = hj_problem(name)
    # the same grid points
    for a, b in zip(grid.axes, hgrid.coordinate_vectors):
        assert np.allclose(a, np.asarray(b), atol=1e-5), name  # hj_reachability computes in float32 by default
    settings = hj.SolverSettings.with_accuracy("very_high")  # WENO5 + TVD-RK3, CFL 0.75, global LF
    v0 = jnp.asarray(l0)
    tj = jnp.asarray(times)
    t0 = time.perf_counter()
    hv = hj.solve(settings, dyn, hgrid, tj, v0, progress_bar=False).block_until_ready()
    hj_first = time.perf_counter() - t0
    rs = reach.Settings(scheme="weno5", integrator="rk3", mode="set")
    reach.solve(system, grid, l0, times, rs)  # warm-up (numba cache load)
    hj_walls, our_walls, hj_cpu, our_cpu = [], [], [], []
    for _ in range(runs):  # interleaved, so both see the same machine load
        t0, c0 = time.perf_counter(), time.process_time()
        hv = hj.solve(settings, dyn, hgrid, tj, v0, progress_bar=False).block_until_ready()
        hj_walls.append(time.perf_counter() - t0)
        hj_cpu.append(time.process_time() - c0)
        t0, c0 = time.perf_counter(), time.process_time()
        sol = reach.solve(system, grid, l0, times, rs)
        our_walls.append(time.perf_counter() - t0)
        our_cpu.append(time.process_time() - c0)
    hv = np.asarray(hv)
    row = dict(problem=name, runs=runs, hj_first_call_s=hj_first, hj_median_s=statistics.median(hj_walls),
               reach_median_s=statistics.median(our_walls), hj_min_s=min(hj_walls), reach_min_s=min(our_walls))
    row["hj_cpu_median_s"], row["reach_cpu_median_s"] = statistics.median(hj_cpu), statistics.median(our_cpu)
    row["speedup_median"] = row["hj_median_s"] / row["reach_median_s"]
    row["speedup_min"] = row["hj_min_s"] / row["reach_min_s"]
    near = np.abs(sol.values) < 3 * grid.spacing[0]
    row["max_abs_diff_near_front"] = float(np.max(np.abs(hv - sol.values)[near]))
    if exact is not None:
        m = reach.default_margin(grid)
        row["hj"] = B.disk_accuracy(grid, times, hv, exact, m)
        row["reach"] = B.disk_accuracy(grid, times, sol.values, exact, m)
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problems", nargs="+", default=list(B.PROBLEMS), choices=B.PROBLEMS)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--json", metavar="PATH")
    ap.add_argument("--x64", action="store_true", help="run JAX in float64 (hj_reachability's default is float32)")
    from _common import add_docs_option, write_docs
    add_docs_option(ap)
    args = ap.parse_args(argv)
    if args.x64:
        jax.config.update("jax_enable_x64", True)
    rows = [run(name, args.runs) for name in args.problems]
    info = dict(jax=jax.__version__, jax_x64=bool(args.x64), hj_reachability=getattr(hj, "__version__", "?"),
                devices=str(jax.devices()),
                **B.machine())
    print(f"machine: {info}")
    table = ["| problem | hj_reachability s (CPU s) | reach s (CPU s) | speedup (median / min) | hj raw lag cells "
             "| reach raw lag cells "
             "| hj raw IoU | reach raw IoU | contains (1-cell margin): hj / reach | max abs diff near front |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        h, o = r.get("hj", {}), r.get("reach", {})

        def g(d, k, spec):
            return format(d[k], spec) if k in d else "n/a"
        contains = f"{'yes' if h['contains'] else 'NO'} / {'yes' if o['contains'] else 'NO'}" if h else "n/a"
        table.append(f"| {r['problem']} | {r['hj_median_s']:.3f} ({r['hj_cpu_median_s']:.2f}) | "
                     f"{r['reach_median_s']:.3f} ({r['reach_cpu_median_s']:.2f}) | "
                     f"{r['speedup_median']:.1f}x / {r['speedup_min']:.1f}x | {g(h, 'lag_cells', '.2f')} | "
                     f"{g(o, 'lag_cells', '.2f')} | {g(h, 'iou_raw', '.4f')} | {g(o, 'iou_raw', '.4f')} | {contains} | "
                     f"{r['max_abs_diff_near_front']:.1e} |")
    print("\n".join(table))
    write_docs(args, "peer_hj_reachability", [("hj_reachability and reach, set mode", "\n".join(table), info)])
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(machine=info, rows=rows), f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
