"""Benchmark of one closed-loop step (predict every person, then plan) on a scenario (issue 6).

Two measurements per predictor and planner:
- in the loop: one whole episode of the scenario; per step the summed prediction wall time (split into the
  predictor's own timing keys: grid/system setup, solve, contour), the plan's wall time, and their sum; the
  median and the max over the steps (the first step, which pays for Numba loading and the NLP's first solve,
  is reported separately as `first_step_s`);
- one fixed step: at the episode's step where the robot was closest to a person (the hardest plan), the same
  prediction and plan repeated `--repeats` times (`_common.median_time`; the planner keeps its warm start).
The target: a median step of at most 0.5 s on the default scenario, so the robot can replan at 2 Hz.

The crowd case (`--cases crowd`, issue 11): a recorded ETH/UCY window with 6 replayed people
(`safeplan.recorded.window_scenarios`, `--crowd-window`, default students001#0) under the observed-heading model,
the BA-FRS with each planner, in the same run with `predictor.bafrs.cache = true` (after: every person's set
looked up in the symmetry table and moved rigidly) and `predictor.bafrs.cache = false` (before: one direct
BA-FRS solve per person per replan). Per replan, predict + plan: wall time (the episode's own timing) and CPU
time (time.process_time around the observation/prediction of every person and around the plan), medians over
the episode's replans (the first replan is left out and reported as `first_step_s`); `people_median` is the
number of people predicted per replan (the sensing range is raised to `--crowd-sensing-range`, 50 m, so that
every person present in the recording is predicted). The symmetry table lives in a temporary
`$SAFEPLAN_CACHE`: the first cached episode builds the entries it needs on first use (`first_episode_*`: the
whole episode, those solves included), the timed cached episodes find them (warm). Target: a median step of at
most 0.1 s with the cache.

Code before / after (`--baseline REF`, issue 11's leftovers): the crowd case's cached episodes run again with the
code of the git revision REF (`git archive REF` into a temporary folder, the episodes in a subprocess whose
`PYTHONPATH` puts that copy first) and with the working tree, in the same run, alternating `--baseline-rounds`
times (default 2; before, after, before, after, ...), each round `--crowd-episodes` episodes after an untimed
warm-up episode; every episode's per-replan CPU medians are pooled per side and their median reported, with
`speedup_cpu` = before / after of the median CPU step. `--skip-uncached` leaves out the (slow) cache-off rows.

    python benchmarks/bench_closed_loop.py [--cases default crowd] [--scenario misspecified_goal]
                                           [--predictors bafrs bayes frs] [--planners nlp spline] [--seed 0]
                                           [--crowd-window students001#0] [--crowd-duration 12]
                                           [--crowd-sensing-range 50] [--crowd-episodes 2] [--repeats 5]
                                           [--baseline REF] [--baseline-rounds 2] [--skip-uncached]
                                           [--json] [--write-docs]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, median_time, parser, write_docs  # noqa: E402

from safeplan import load_scenario, simulate  # noqa: E402
from safeplan.scenario import scenario_from_dict  # noqa: E402
from safeplan.simulate import build_planner, build_predictor  # noqa: E402

simulate_module = sys.modules["safeplan.simulate"]   # the module (the package exports its function `simulate`)


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def fixed_step(sc, predictor_kind, planner_kind, episode, repeats):
    """Repeat the prediction(s) and plan of the episode's step closest to a person: (median s, split)."""
    best, k_best = np.inf, 0
    for k, s in enumerate(episode.steps):
        for hs in s.humans:
            if hs.observed is not None:
                d = float(np.hypot(*(np.asarray(hs.observed) - np.asarray(s.robot_state[:2]))))
                if d < best:
                    best, k_best = d, k
    step = episode.steps[k_best]
    models = [h.model.build() for h in sc.humans]
    preds = [build_predictor(sc.predictor, m, predictor_kind) for m in models]
    planner = build_planner(sc, planner_kind)
    times = sc.predictor.times(step.t, min(sc.predictor.horizon_for(planner_kind), planner.horizon))
    obstacles = sc.world.geometries()
    split = {"predict": [], "plan": []}

    def once():
        t0 = time.perf_counter()
        occs = []
        for p, h, hs in zip(preds, sc.humans, step.humans):
            if hs.observed is not None and hs.occupancy is not None:
                occs.append(p.predict(hs.observed, hs.belief, times).buffer(h.radius))
        t1 = time.perf_counter()
        plan = planner.plan(step.robot_state, sc.robot.goal, obstacles=obstacles, humans=occs, t0=step.t)
        t2 = time.perf_counter()
        split["predict"].append(t1 - t0)
        split["plan"].append(t2 - t1)
        return plan

    med, _, _ = median_time(once, repeats)
    n = repeats
    return med, _median(split["predict"][-n:]), _median(split["plan"][-n:]), step.t, best


class StepCPU:
    """CPU time (time.process_time) of one closed-loop step: every person's observation and prediction
    (`safeplan.simulate._observe_and_predict`, wrapped while the context is open) and the plan (the planner
    object's `plan`, wrapped by `planner`). `steps` holds (predict CPU s, plan CPU s) per replan."""

    def __init__(self):
        self.steps: list = []
        self._predict = 0.0

    def __enter__(self):
        original = self._original = simulate_module._observe_and_predict

        def observe_and_predict(*a, **k):
            c0 = time.process_time()
            try:
                return original(*a, **k)
            finally:
                self._predict += time.process_time() - c0

        simulate_module._observe_and_predict = observe_and_predict
        return self

    def __exit__(self, *exc):
        simulate_module._observe_and_predict = self._original

    def planner(self, planner):
        plan = planner.plan

        def timed_plan(*a, **k):
            c0 = time.process_time()
            try:
                return plan(*a, **k)
            finally:
                self.steps.append((self._predict, time.process_time() - c0))
                self._predict = 0.0

        planner.plan = timed_plan
        return planner


def crowd_window(label: str, duration: float) -> dict:
    """The scenario dict of the recorded window `label` ("scene#k", as `window_scenarios` names them)."""
    from safeplan.recorded import window_scenarios
    scene, _, k = label.partition("#")
    windows = window_scenarios(scenes=[scene], windows=int(k or 0) + 1, duration=duration)
    for w in windows:
        if w.label == label:
            return w.data
    raise SystemExit(f"--crowd-window: {label!r} is not one of {[w.label for w in windows]}")


def crowd_episode(data: dict, planner_kind: str, cache: bool, seed: int, duration: float | None = None) -> dict:
    """One episode of the window with the BA-FRS (cache on or off) and the planner: per-replan wall and CPU."""
    data = {**data, "predictor": {**data["predictor"], "bafrs": {**data["predictor"]["bafrs"], "cache": cache}}}
    sc = scenario_from_dict(data, source="bench_closed_loop crowd")
    cpu = StepCPU()
    planner = cpu.planner(build_planner(sc, planner_kind))
    c0, w0 = time.process_time(), time.perf_counter()
    with cpu:
        ep = simulate(sc, predictor="bafrs", planner=planner, seed=seed, duration=duration,
                      keep_occupancies=False)
    total_cpu, total_wall = time.process_time() - c0, time.perf_counter() - w0
    steps, cpus = ep.steps[1:], cpu.steps[1:]
    return {"steps": len(ep.steps), "people_median": _median([sum(h.predict_time > 0 for h in s.humans)
                                                               for s in steps]),
            "step_median_s": _median([s.step_time for s in steps]),
            "step_cpu_median_s": _median([a + b for a, b in cpus]),
            "predict_median_s": _median([s.predict_time for s in steps]),
            "predict_cpu_median_s": _median([a for a, _ in cpus]),
            "plan_median_s": _median([s.plan_time for s in steps]),
            "plan_cpu_median_s": _median([b for _, b in cpus]),
            "step_max_s": max((s.step_time for s in steps), default=float("nan")),
            "first_step_s": ep.steps[0].step_time if ep.steps else float("nan"),
            "episode_wall_s": total_wall, "episode_cpu_s": total_cpu, "end": ep.outcome["end_reason"]}


def crowd_case(args) -> None:
    """The crowd case: cache on (cold, then warm) and off, each planner; one table."""
    data = crowd_window(args.crowd_window, args.crowd_duration)
    data = {**data, "run": {**data["run"], "sensing_range": args.crowd_sensing_range}}
    rows = []
    previous = os.environ.get("SAFEPLAN_CACHE")
    with tempfile.TemporaryDirectory(prefix="bench-closed-loop-cache-") as folder:
        os.environ["SAFEPLAN_CACHE"] = folder
        try:
            from reach import cache as rcache
            rcache._MEMORY.clear()                    # no table from an earlier case in this process
            for planner in args.planners:
                crowd_episode(data, planner, False, args.seed, duration=1.0)  # Numba, CasADi loaded: untimed
                first = crowd_episode(data, planner, True, args.seed) if not rows else None
                for cache in (True,) if args.skip_uncached else (True, False):
                    runs = [crowd_episode(data, planner, cache, args.seed)
                            for _ in range(args.crowd_episodes if cache else 1)]
                    best = min(runs, key=lambda r: r["step_cpu_median_s"])
                    row = {"planner": planner, "bafrs_cache": cache, **best}
                    if cache and first is not None:
                        row["first_episode_wall_s"] = first["episode_wall_s"]
                        row["first_episode_cpu_s"] = first["episode_cpu_s"]
                    rows.append(row)
        finally:
            if previous is None:
                os.environ.pop("SAFEPLAN_CACHE", None)
            else:
                os.environ["SAFEPLAN_CACHE"] = previous
    for planner in args.planners:
        pair = [r for r in rows if r["planner"] == planner]
        if len(pair) == 2:
            on, off = pair
            on["speedup_cpu"] = off["step_cpu_median_s"] / on["step_cpu_median_s"]
            on["speedup_wall"] = off["step_median_s"] / on["step_median_s"]
    cols = ["planner", "bafrs_cache", "steps", "people_median", "step_median_s", "step_cpu_median_s",
            "predict_median_s", "predict_cpu_median_s", "plan_median_s", "plan_cpu_median_s", "step_max_s",
            "first_step_s", "speedup_cpu", "speedup_wall", "episode_wall_s", "episode_cpu_s",
            "first_episode_wall_s", "first_episode_cpu_s", "end"]
    rows = [{c: r.get(c) for c in cols} for r in rows]
    pc = data["predictor"]
    emit(f"closed-loop step with a crowd: recorded window {args.crowd_window}, {len(data['humans'])} people, "
         "BA-FRS cache on (after) vs off (before)", rows, args.json,
         meta={"scenario": data["name"], "duration_s": args.crowd_duration,
               "sensing_range_m": data["run"]["sensing_range"], "horizon_s": pc["horizon"],
               "step_s": pc["step"], "bafrs": pc["bafrs"], "r0": pc["r0"], "replan_s": data["planner"]["replan"],
               "cached_episodes": args.crowd_episodes, "seed": args.seed, "cpus": os.cpu_count(),
               "load_1min": round(os.getloadavg()[0], 2)})


_EPISODE_KEYS = ("step_median_s", "step_cpu_median_s", "predict_cpu_median_s", "plan_median_s", "plan_cpu_median_s",
                 "step_max_s", "episode_cpu_s")


def worker_episodes(args) -> None:
    """`--crowd-worker PLANNER`: an untimed warm-up episode, then `--crowd-episodes` cached episodes of the crowd
    window with the code this process imports; prints their results as one JSON list (for `--baseline`)."""
    data = crowd_window(args.crowd_window, args.crowd_duration)
    data = {**data, "run": {**data["run"], "sensing_range": args.crowd_sensing_range}}
    crowd_episode(data, args.crowd_worker, True, args.seed, duration=1.0)
    crowd_episode(data, args.crowd_worker, True, args.seed)  # builds the symmetry-table entries it needs
    runs = [crowd_episode(data, args.crowd_worker, True, args.seed) for _ in range(args.crowd_episodes)]
    print(json.dumps(runs, default=float))


def _export(ref: str, folder: str) -> Path:
    """The repository's files at git revision `ref` (`git archive`), unpacked into `folder`."""
    repo = Path(__file__).resolve().parent.parent
    out = Path(folder) / "baseline"
    out.mkdir()
    archive = subprocess.run(["git", "-C", str(repo), "archive", "--format=tar", ref], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(out)], input=archive, check=True)
    return out


def _pooled(runs: list) -> dict:
    """Medians over episodes of each per-episode figure (each itself a median over the episode's replans)."""
    return {k: _median([r[k] for r in runs]) for k in _EPISODE_KEYS} | {"episodes": len(runs)}


def baseline_case(args) -> None:
    """Code before (git revision --baseline) and after (the working tree): cached crowd episodes, alternating."""
    script = Path(__file__).resolve()
    base_cmd = [sys.executable, str(script), "--crowd-window", args.crowd_window, "--crowd-duration",
                str(args.crowd_duration), "--crowd-sensing-range", str(args.crowd_sensing_range),
                "--crowd-episodes", str(args.crowd_episodes), "--seed", str(args.seed)]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-closed-loop-baseline-") as folder:
        before_tree = _export(args.baseline, folder)
        env_common = {**os.environ, "SAFEPLAN_CACHE": str(Path(folder) / "cache")}
        for planner in args.planners:
            runs = {"before": [], "after": []}
            for _ in range(args.baseline_rounds):
                for side, tree in (("before", before_tree), ("after", script.parent.parent)):
                    env = {**env_common, "PYTHONPATH": os.pathsep.join([str(tree), env_common.get("PYTHONPATH", "")])}
                    out = subprocess.run(base_cmd + ["--crowd-worker", planner], env=env, cwd=str(tree), check=True,
                                         capture_output=True, text=True).stdout
                    runs[side] += json.loads(out.strip().splitlines()[-1])
            before, after = _pooled(runs["before"]), _pooled(runs["after"])
            for side, pooled in (("before", before), ("after", after)):
                row = {"planner": planner, "code": args.baseline if side == "before" else "working tree", **pooled}
                if side == "after":
                    row["speedup_cpu"] = before["step_cpu_median_s"] / after["step_cpu_median_s"]
                    row["plan_speedup_cpu"] = before["plan_cpu_median_s"] / after["plan_cpu_median_s"]
                rows.append(row)
    cols = ["planner", "code", "episodes", *_EPISODE_KEYS, "speedup_cpu", "plan_speedup_cpu"]
    rows = [{c: r.get(c) for c in cols} for r in rows]
    emit(f"closed-loop step with a crowd, code before ({args.baseline}) and after (working tree): recorded window "
         f"{args.crowd_window}, BA-FRS cache on", rows, args.json,
         meta={"baseline": args.baseline, "rounds": args.baseline_rounds, "episodes_per_round": args.crowd_episodes,
               "seed": args.seed, "cpus": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2)})


def default_case(args) -> None:
    """The default case: one episode of --scenario per predictor and planner, and its hardest step."""
    sc = load_scenario(args.scenario)
    rows = []
    for planner in args.planners:
        for predictor in args.predictors:
            ep = simulate(sc, predictor=predictor, planner=planner, seed=args.seed)
            steps = ep.steps[1:] if len(ep.steps) > 1 else ep.steps
            pred_t = [s.predict_time for s in steps]
            plan_t = [s.plan_time for s in steps]
            step_t = [s.step_time for s in steps]
            keys = sorted({k for s in steps for h in s.humans for k in h.timing if k in ("setup", "solve", "contour")})
            split = {k: _median([sum(h.timing.get(k, 0.0) for h in s.humans) for s in steps]) for k in keys}
            med_fixed, pred_fixed, plan_fixed, t_fixed, d_fixed = fixed_step(sc, predictor, planner, ep, args.repeats)
            row = {"predictor": predictor, "planner": planner, "steps": len(ep.steps),
                   "step_median_s": _median(step_t), "step_max_s": max(step_t) if step_t else float("nan"),
                   "predict_median_s": _median(pred_t), "plan_median_s": _median(plan_t)}
            row.update({f"predict_{k}_s": v for k, v in split.items()})
            row.update({"first_step_s": ep.steps[0].step_time, "fixed_step_median_s": med_fixed,
                        "fixed_predict_s": pred_fixed, "fixed_plan_s": plan_fixed, "fixed_step_t": t_fixed})
            for k in ("predict_setup_s", "predict_solve_s", "predict_contour_s"):
                row.setdefault(k, float("nan"))
            rows.append(row)
    cols = ["predictor", "planner", "steps", "step_median_s", "step_max_s", "predict_median_s", "predict_setup_s",
            "predict_solve_s", "predict_contour_s", "plan_median_s", "first_step_s", "fixed_step_median_s",
            "fixed_predict_s", "fixed_plan_s", "fixed_step_t"]
    rows = [{c: r.get(c) for c in cols} for r in rows]
    pc = sc.predictor
    emit(f"closed-loop step on {sc.name}", rows, args.json,
         meta={"horizon_s": dict(pc.horizons) or pc.horizon, "step_s": pc.step, "bafrs": pc.kwargs("bafrs"),
               "planner_horizon_s": sc.planner.horizon, "replan_s": sc.planner.replan, "seed": args.seed,
               "cpus": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2)})


def main(argv=None):
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", choices=["default", "crowd"], default=["default", "crowd"])
    p.add_argument("--scenario", default="misspecified_goal")
    p.add_argument("--predictors", nargs="+", default=["bafrs", "bayes", "frs"])
    p.add_argument("--planners", nargs="+", default=["nlp", "spline"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--crowd-window", default="students001#0", help="the recorded window of the crowd case")
    p.add_argument("--crowd-duration", type=float, default=12.0, help="episode length of the crowd case (s)")
    p.add_argument("--crowd-sensing-range", type=float, default=50.0,
                   help="sensing range of the crowd case (m; the window's own is 5 m): large, so that every "
                        "person in the scene is predicted at every replan")
    p.add_argument("--crowd-episodes", type=int, default=2,
                   help="cached episodes per planner in the crowd case (the one with the lowest median CPU step "
                        "is reported; the uncached path runs once)")
    p.add_argument("--baseline", default=None, metavar="REF",
                   help="also run the crowd case's cached episodes with the code of git revision REF (before) and "
                        "the working tree (after), alternating")
    p.add_argument("--baseline-rounds", type=int, default=2, help="alternations of --baseline (default 2)")
    p.add_argument("--skip-uncached", action="store_true", help="crowd case: leave out the cache-off episodes")
    p.add_argument("--crowd-worker", default=None, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.crowd_worker:
        worker_episodes(args)
        return
    if args.baseline and "crowd" in args.cases:
        baseline_case(args)
    if "default" in args.cases:
        default_case(args)
    if "crowd" in args.cases:
        crowd_case(args)
    write_docs(args, "bench_closed_loop" if "default" in args.cases else "bench_closed_loop_crowd")


if __name__ == "__main__":
    main()
