"""One episode of a sweep, in a worker: `run_episode(job) -> row`, the thread settings, and the local pool's
worker initializer (one Numba thread, SIGINT left to the parent, and a watchdog that ends the worker when its
parent is gone, even after a SIGKILL of the parent)."""
from __future__ import annotations

import json
import os
import signal
import socket
import threading
import time
from contextlib import contextmanager
from pathlib import Path

#: s: how often a local worker checks that the process that started it is still there.
PARENT_POLL = 0.25


def run_episode(job: dict) -> dict:
    """Run one episode of a sweep and return its results row (a dict of the `Sweep.columns` it knows).

    Parameters
    ----------
    job : from `EpisodeSpec.job`. Numba uses `job["threads"]` threads.

    Returns
    -------
    dict : the row. An exception inside the episode gives a row with status "error" and the message instead
    of raising. With job["keep_episode"] the row also holds the episode (`Episode.to_dict()`) under
    "_episode".
    """
    t0, c0 = time.perf_counter(), time.process_time()
    _limit_threads(job.get("threads", 1))
    row = {"episode_id": job["episode_id"], "scenario": job["scenario"], "predictor": job["predictor"],
           "planner": job["planner"], "seed": job["seed"], **job["params"],
           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    episode = None
    try:
        import warnings

        from ..metrics import METRICS, compute_metrics, coverage_pairs
        from ..scenario import scenario_from_dict
        from ..simulate import simulate
        scenario = scenario_from_dict(job["data"], source=job["source"], base=job["base"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            episode = simulate(scenario, predictor=job["predictor"], planner=job["planner"])
        row["predictor"] = episode.predictor     # a scenario's calibration file decides the predictor
        metrics = compute_metrics(episode)
        row.update({m: metrics.get(m) for m, _ in METRICS})
        row.update(status="ok", end_reason=episode.outcome.get("end_reason"), n_humans=len(scenario.humans),
                   contact_speed=_contact_speed(episode),
                   coverage_lookahead=json.dumps(_coverage_by_lookahead(coverage_pairs(episode))))
        if job.get("save_dir"):
            Path(job["save_dir"]).mkdir(parents=True, exist_ok=True)
            episode.save(Path(job["save_dir"]) / f"{job['episode_id']}.npz")
    except Exception as exc:  # noqa: BLE001 - one broken episode must not end the sweep
        row.update(status="error", error=f"{type(exc).__name__}: {exc}"[:500])
    row["wall_time"] = time.perf_counter() - t0
    row["cpu_time"] = time.process_time() - c0
    for k, v in row.items():
        if isinstance(v, (list, dict)):
            row[k] = json.dumps(v)
    if job.get("keep_episode") and row.get("status") == "ok":
        row["_episode"] = episode.to_dict()      # plain data: an Episode's occupancies do not pickle
    return row


def _contact_speed(episode) -> float | None:
    """The robot's speed (m/s) at its first contact with a person, None without contact (near 0: a person
    walked into a robot that had stopped, which a replayed person, who does not react, may well do)."""
    import numpy as np
    contacts = episode.outcome.get("collisions") or []
    if not contacts:
        return None
    t = min(float(c["time"]) for c in contacts)
    j = max(0, min(len(episode.controls) - 1, int(np.searchsorted(episode.times, t, side="right")) - 1))
    return float(episode.controls[j, 0]) if len(episode.controls) else 0.0


def _coverage_by_lookahead(pairs) -> dict:
    """{look-ahead (s, 2 decimals): [inside, total]} from metrics.coverage_pairs rows (t_k, i, tau, inside, ...)."""
    out: dict = {}
    for t_k, _, tau, inside, *_ in pairs:
        key = f"{tau - t_k:.2f}"
        cell = out.setdefault(key, [0, 0])
        cell[0] += int(bool(inside))
        cell[1] += 1
    return dict(sorted(out.items(), key=lambda kv: float(kv[0])))


def _limit_threads(n: int):
    """Numba's thread count for this process (or Dask worker thread), at most its configured maximum."""
    try:
        import numba
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    except Exception:  # noqa: BLE001 - numba missing or no threading layer: nothing to limit
        pass


def init_local_worker(threads: int, parent_pid: int | None = None):
    """Initializer of the local pool's worker processes: Numba threads, SIGINT ignored (the parent handles
    Ctrl-C and ends its workers), and a watchdog thread that exits this process as soon as `parent_pid` is no
    longer its parent (the parent died, even by SIGKILL, and the worker was re-parented)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _limit_threads(threads)
    if parent_pid is not None:
        watch_parent(parent_pid)


def watch_parent(parent_pid: int, period: float = PARENT_POLL) -> threading.Thread:
    """Start a daemon thread that ends this process (exit code 1) once its parent is not `parent_pid`."""
    def watch():
        while os.getppid() == parent_pid:
            time.sleep(period)
        os._exit(1)
    thread = threading.Thread(target=watch, name="safeplan-parent-watchdog", daemon=True)
    thread.start()
    return thread


@contextmanager
def thread_env(threads: int):
    """A context in which processes started (the local pool's spawned workers, a dask LocalCluster's) get
    OMP/OpenBLAS/MKL/Numba limited to `threads` threads: several threaded libraries in each of several workers
    only contend (OpenBLAS threads even spin), and one episode per core is the fastest here."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
    old = {k: os.environ.get(k) for k in names}
    for k in names:
        os.environ[k] = str(threads)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
