"""Benchmark of the symmetry cache of BA-FRS predictions (reach.CachedBAFRSPredictor, issue 11 items 1, 4, 5).

Settings: the recorded benchmark's (rational / irrational around the observed heading, sigma 0.3, delta 0.1,
gamma 1, r0 0.2 m, cell 0.25 m, 15 belief cells, horizon 1.5 s in steps of 0.25 s, speed the 90th percentile of
biwi_eth's recorded speeds, 1.83 m/s) and the eth_replay scenario's (sigma 0.35, delta 0.05, r0 0.22 m, cell 0.3 m,
21 belief cells, speed 1.8 m/s, horizon 2 s in steps of 0.25 s). Per setting, in the same run:
- direct: one `reach.BAFRSPredictor.predict` (the solve the cache replaces; before);
- build: the whole table (one solve per belief interval) into an empty cache folder, in 1 and in 2 processes;
- load: the whole table read back from disk in a fresh in-memory state;
- cached: one `CachedBAFRSPredictor.predict` (lookup, rigid motion, Occupancy) at random positions, headings
  and beliefs;
- step6: a closed-loop step's prediction side: 6 people predicted and clipped to their reach disk
  (`safeplan.simulate.clip_to_reach`), cached (after) and direct (before); step6_preclipped: 6 predictions from
  a table built with clip_to_reach=True (the clip done once per entry);
- area ratio: the cached set's area at the horizon over the direct solve's (the cost of the table's belief
  intervals and containment margin), median over random beliefs.
First call: a fresh process on a warm Numba cache, `import reach` then one direct prediction, and the same
with scipy.optimize imported first (what `import reach` did before it became lazy).

    python benchmarks/bench_cache.py [--json] [--repeats 5] [--write-docs]
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, median_time, parser, write_docs  # noqa: E402

import reach  # noqa: E402
from reach import cache as rcache  # noqa: E402
from safeplan.simulate import clip_to_reach  # noqa: E402

SETTINGS = {
    "recorded": dict(model=dict(sigma=0.3, speed=1.833), opts=dict(delta=0.1, gamma=1.0, r0=0.2, cell=0.25,
                                                                   belief_cells=15), horizon=1.5, step=0.25),
    "eth_replay": dict(model=dict(sigma=0.35, speed=1.8), opts=dict(delta=0.05, gamma=1.0, r0=0.22, cell=0.3,
                                                                    belief_cells=21), horizon=2.0, step=0.25),
}


def cpu_and_wall(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    return time.process_time() - c0, time.perf_counter() - w0, out


def people(rng, n):
    """n random people: positions (n, 2) m, beliefs (n, 2), headings (n,) rad."""
    p = rng.uniform(0.05, 0.95, n)
    return rng.uniform(-6, 6, (n, 2)), np.stack([p, 1 - p], 1), rng.uniform(-np.pi, np.pi, n)


def bench_setting(name: str, cfg: dict, repeats: int, folder: str) -> dict:
    speed, r0 = cfg["model"]["speed"], cfg["opts"]["r0"]
    times = np.arange(0.0, cfg["horizon"] + 1e-9, cfg["step"])
    human = reach.RationalIrrationalHuman(nominal_heading=0.0, **cfg["model"])
    rng = np.random.default_rng(0)
    row = {"setting": name}

    direct = reach.BAFRSPredictor(human, **{"belief_estimate": "bound", **cfg["opts"]})  # the allowance of the table
    direct.predict((0.0, 0.0), (0.9, 0.1), times)  # compile / load the kernels
    c0 = time.process_time()
    med, _, _ = median_time(lambda: direct.predict((0.0, 0.0), (0.9, 0.1), times), repeats, warmup=0)
    row["direct_ms"] = 1e3 * med
    row["direct_cpu_ms"] = 1e3 * (time.process_time() - c0) / repeats

    def fresh(sub, processes):
        rcache._MEMORY.clear()
        pred = rcache.CachedBAFRSPredictor(human, cache_dir=os.path.join(folder, sub), **cfg["opts"])
        cpu, wall, counts = cpu_and_wall(lambda: pred.build(times, processes=processes))
        assert counts["built"] == pred.belief_intervals
        return pred, cpu, wall

    pred, cpu1, wall1 = fresh(f"{name}-serial", 1)
    row["entries"] = pred.belief_intervals
    row["build_1proc_s"], row["build_1proc_cpu_s"] = wall1, cpu1
    _, _, wall2 = fresh(f"{name}-pool", 2)
    row["build_2proc_s"] = wall2
    rcache._MEMORY.clear()
    pred = rcache.CachedBAFRSPredictor(human, cache_dir=os.path.join(folder, f"{name}-serial"), **cfg["opts"])
    _, wall, counts = cpu_and_wall(lambda: pred.build(times))
    assert counts["disk"] == pred.belief_intervals
    row["load_ms"] = 1e3 * wall

    pos, bel, hs = people(rng, 200)
    per = []
    c0 = time.process_time()
    for _ in range(repeats):
        w0 = time.perf_counter()
        for x, b, h in zip(pos, bel, hs):
            pred.predict(x, b, times + 3.0, heading=h)
        per.append((time.perf_counter() - w0) / len(pos))
    row["cached_ms"] = 1e3 * statistics.median(per)
    row["cached_cpu_ms"] = 1e3 * (time.process_time() - c0) / (repeats * len(pos))

    pos6, bel6, hs6 = people(rng, 6)

    def step(predict):
        return [clip_to_reach(predict(x, b, h), x, r0, speed) for x, b, h in zip(pos6, bel6, hs6)]

    c0 = time.process_time()
    med, _, _ = median_time(lambda: step(lambda x, b, h: pred.predict(x, b, times, heading=h)), repeats, warmup=0)
    row["step6_cached_ms"] = 1e3 * med
    row["step6_cached_cpu_ms"] = 1e3 * (time.process_time() - c0) / repeats
    clipped = rcache.CachedBAFRSPredictor(human, cache_dir=os.path.join(folder, f"{name}-clipped"),
                                          clip_to_reach=True, **cfg["opts"])
    clipped.build(times)
    med, _, _ = median_time(lambda: [clipped.predict(x, b, times, heading=h) for x, b, h in zip(pos6, bel6, hs6)],
                            repeats)
    row["step6_preclipped_ms"] = 1e3 * med

    def direct_one(x, b, h):
        model = reach.RationalIrrationalHuman(nominal_heading=h, **cfg["model"])
        return reach.BAFRSPredictor(model, **{"belief_estimate": "bound", **cfg["opts"]}).predict(x, b, times)

    med, _, _ = median_time(lambda: step(direct_one), max(1, repeats // 2), warmup=0)
    row["step6_direct_ms"] = 1e3 * med

    ratios = []
    for p in rng.uniform(0.0, 1.0, 6):
        a = pred.predict((0.0, 0.0), (p, 1 - p), times).sets[-1].area
        d = direct.predict((0.0, 0.0), (p, 1 - p), times).sets[-1].area
        ratios.append(a / d)
    row["area_ratio"] = statistics.median(ratios)
    row["area_ratio_max"] = max(ratios)
    return row


FIRST_CALL = """
import time, sys
t0 = time.perf_counter()
c0 = time.process_time()
{pre}
import reach, numpy as np
t1 = time.perf_counter()
h = reach.RationalIrrationalHuman(sigma=0.3, speed=1.833)
p = reach.BAFRSPredictor(h, delta=0.1, r0=0.2, cell=0.25, belief_cells=15)
p.predict((0.0, 0.0), (0.9, 0.1), np.arange(0, 1.5 + 1e-9, 0.25))
t2 = time.perf_counter()
c = reach.CachedBAFRSPredictor(h, delta=0.1, r0=0.2, cell=0.25, belief_cells=15, cache_dir={folder!r})
c.predict((1.0, 2.0), (0.9, 0.1), np.arange(0, 1.5 + 1e-9, 0.25), heading=0.5)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, time.process_time() - c0)
"""


def first_call(folder: str, repeats: int) -> list:
    """Fresh processes: (import s, first direct prediction s, first cached prediction from disk s), medians."""
    rows = []
    for label, pre in (("lazy scipy (after)", ""), ("scipy.optimize imported first (before)", "import scipy.optimize")):
        code = FIRST_CALL.format(pre=pre, folder=os.path.join(folder, "recorded-serial"))
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                             os.environ.get("PYTHONPATH", "")])}
        samples = []
        for _ in range(repeats):
            out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
            samples.append([float(v) for v in out.stdout.split()])
        s = np.median(np.array(samples), axis=0)
        rows.append({"fresh_process": label, "import_s": s[0], "first_direct_predict_s": s[1],
                     "first_cached_predict_s": s[2], "total_s": float(s[:3].sum()), "total_cpu_s": s[3]})
    return rows


def main(argv=None):
    args = parser(__doc__.splitlines()[0]).parse_args(argv)
    warnings.simplefilter("ignore", reach.ReachWarning)
    with tempfile.TemporaryDirectory(prefix="bench-cache-") as folder:
        rows = [bench_setting(name, cfg, args.repeats, folder) for name, cfg in SETTINGS.items()]
        first = first_call(folder, args.repeats)
    meta = {"cpus": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2), "repeats": args.repeats}
    if args.json:
        emit("symmetry cache", rows + first, True, meta=meta)
        return
    emit("BA-FRS symmetry cache: per-person prediction, table build, 6-person step", rows, False, meta=meta)
    print()
    emit("first prediction in a fresh process (warm Numba cache)", first, False)
    write_docs(args, "bench_cache")


if __name__ == "__main__":
    main()
