"""Running a sweep: `run_sweep(sweep, out)` runs the episodes not yet in OUT/results.csv on a local process
pool (default) or a Dask cluster, and writes each row as it finishes; `collect_rows(sweep)` runs episodes and
returns their rows without an output folder (`safeplan compare`).

SIGTERM is handled like SIGINT (the sweep stops, the rows written so far are kept, `SweepRun.interrupted`),
and the local pool's workers are ended with it; a worker whose parent is gone (SIGKILL) exits by itself (see
`worker.init_local_worker`).
"""
from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from .options import check_count, check_scheduler
from .outdir import prepare_out
from .results import EPISODES_FILE, REJECTED_FILE, RESULTS_FILE, ResultsScan, RowWriter, scan_results
from .spec import EpisodeSpec, Sweep, SweepError
from .worker import init_local_worker, run_episode, thread_env

SWEEP_COPY = "sweep.toml"
#: How long to try reaching a Dask scheduler before giving up (distributed's duration syntax).
CONNECT_TIMEOUT = "20s"


@dataclass
class SweepRun:
    """What `run_sweep` did.

    Parameters
    ----------
    out : pathlib.Path
        The output folder.
    total : int
        Episodes in the sweep.
    ran : int
        Episodes run in this call.
    skipped : int
        Episodes skipped because results.csv already had them (resume).
    errors : int
        Episodes run whose row's status is not "ok" (the row records what happened).
    wall_time : float
        Wall time of the run, s.
    interrupted : bool
        Whether the run was stopped by SIGINT or SIGTERM (the rows written so far are kept).
    rows : list
        Result rows kept in memory (empty after `run_sweep`, which writes its rows to results.csv).
    rejected : list
        Rows of results.csv rejected on resume, as (line, reason, text) tuples; those episodes are rerun.
    """

    out: Path
    total: int
    ran: int = 0
    skipped: int = 0
    errors: int = 0
    wall_time: float = 0.0
    interrupted: bool = False
    rows: list = field(default_factory=list)
    rejected: list = field(default_factory=list)

    @property
    def episodes_per_minute(self) -> float:
        """Episodes run per minute of wall time (nan when no time was measured)."""
        return 60.0 * self.ran / self.wall_time if self.wall_time > 0 else float("nan")


def planned_files(sweep: Sweep, save_episodes: bool = False) -> list:
    """Every file (relative to OUT) a run of `sweep` may write."""
    from ..summary import summary_files
    names = [RESULTS_FILE, REJECTED_FILE, SWEEP_COPY, EPISODES_FILE]
    names += summary_files(list(sweep.scenarios), list(sweep.axis_columns))
    if save_episodes:
        names += [f"episodes/{e.episode_id}.npz" for e in sweep.episodes]
    return names


def run_sweep(sweep: Sweep, out, workers: int | None = None, scheduler: str | None = None, resume: bool = False,
              force: bool = False, progress: bool = True, threads: int | None = None, save_episodes: bool = False,
              summary: bool = True, limit: int | None = None) -> SweepRun:
    """Run a sweep's episodes not yet in OUT/results.csv and write their rows as they finish.

    Parameters
    ----------
    sweep : Sweep
        The sweep, from `load_sweep`.
    out : str or os.PathLike
        The output folder (rules for an existing one: `safeplan.sweep.outdir`).
    workers : int, optional
        Local worker processes, at least 1; default os.cpu_count().
    scheduler : str or distributed.Client, optional
        A Dask scheduler address instead of the local pool ("tcp://host:8786"), or a `distributed.Client`.
    resume : bool
        Continue the same sweep in `out`, skipping the episodes already in results.csv.
    force : bool
        Remove the files a sweep wrote in `out` and start again.
    progress : bool
        Show a progress bar (tqdm).
    threads : int, optional
        Numba threads per episode, at least 1; default 1 (one episode per core).
    save_episodes : bool
        Also write OUT/episodes/<id>.npz (on a cluster the folder must be shared).
    summary : bool
        Write the summary tables and figures at the end.
    limit : int, optional
        Run at most this many of the missing episodes (at least 1; for trials).

    Returns
    -------
    SweepRun
        What was run, skipped and rejected, and the wall time.

    Raises
    ------
    SweepError
        Before anything runs, for bad options or an output folder it must not touch; or when a worker process
        dies (the rows written so far are kept, and ``resume=True`` finishes the sweep).

    Notes
    -----
    SIGINT and SIGTERM stop the sweep and keep the rows written so far (`SweepRun.interrupted`).
    """
    workers = check_count("--workers", workers)
    threads = check_count("--threads", threads)
    limit = check_count("--limit", limit)
    if scheduler is not None:
        scheduler = check_scheduler(scheduler)
    columns = sweep.columns
    with prepare_out(out, sweep, resume=resume, force=force,
                     will_write=planned_files(sweep, save_episodes)) as folder:
        out = folder.path
        results = out / RESULTS_FILE
        if resume and results.exists():
            folder.record(REJECTED_FILE)         # listed first: the scan may move broken rows there
        scan = scan_results(results, columns) if resume else ResultsScan()
        done = scan.done
        todo = sorted((e for e in sweep.episodes if e.episode_id not in done), key=_cost_rank)
        if limit is not None:
            todo = todo[:limit]
        run = SweepRun(out=out, total=len(sweep.episodes), skipped=len(done & {e.episode_id for e in sweep.episodes}),
                       rejected=scan.rejected)
        save_dir = str((out / "episodes").resolve()) if save_episodes else None
        t0 = time.perf_counter()
        bar = writer = None
        try:
            with sigterm_as_interrupt():
                if not todo:
                    _write_manifest(sweep, folder)
                else:
                    # connect first: a scheduler that cannot be reached leaves the output folder as it was
                    with _executor(workers, scheduler, threads) as (executor, n_threads):
                        _write_manifest(sweep, folder)
                        folder.record(RESULTS_FILE)
                        if save_episodes:
                            folder.record(*[f"episodes/{e.episode_id}.npz" for e in todo])
                        writer = RowWriter(results, columns)
                        if progress:
                            from tqdm.auto import tqdm
                            bar = tqdm(total=len(todo), desc=f"sweep {sweep.name}", unit="episode", smoothing=0.1)

                        def on_row(row):
                            writer.write(row)
                            _count_row(run, row, bar)
                        _drain(executor, [e.job(sweep.scenarios, n_threads, save_dir) for e in todo], on_row)
        except KeyboardInterrupt:
            run.interrupted = True
        except BrokenExecutor as exc:
            raise SweepError(f"a worker process died ({exc}); the {run.ran} rows written so far are kept in "
                             f"{results}: run again with --resume to finish") from None
        finally:
            if writer is not None:
                writer.close()
            if bar is not None:
                bar.close()
            run.wall_time = time.perf_counter() - t0
        if summary and not run.interrupted:
            from ..summary import summary_files, write_summary
            folder.record(*summary_files(list(sweep.scenarios), list(sweep.axis_columns)))
            write_summary(out)
    return run


def collect_rows(sweep: Sweep, workers: int = 1, threads: int | None = None, progress: bool = True,
                 keep=lambda spec: False) -> list:
    """Run every episode of `sweep` and return their rows (no output folder): in this process when workers
    is 1, else on a local pool. keep(spec) -> True: that row also holds its episode (`Episode.to_dict()`)
    under "_episode"."""
    workers = check_count("--jobs", workers)
    threads = check_count("--threads", threads)
    n_threads = threads or (1 if workers > 1 else (os.cpu_count() or 1))   # in this process: its own threads
    jobs = [(e, e.job(sweep.scenarios, n_threads, keep_episode=bool(keep(e)))) for e in sweep.episodes]
    rows: list = []
    from tqdm.auto import tqdm
    bar = tqdm(total=len(jobs), desc=sweep.name, unit="episode", disable=not progress)
    try:
        with sigterm_as_interrupt():
            if workers == 1:
                for spec, job in jobs:
                    bar.set_postfix_str(f"{spec.predictor} + {spec.planner}, seed {spec.seed}")
                    rows.append(run_episode(job))
                    bar.update(1)
            else:
                with _executor(workers, None, threads) as (executor, _):
                    _drain(executor, [job for _, job in jobs], lambda row: (rows.append(row), bar.update(1)))
    finally:
        bar.close()
    order = {e.episode_id: i for i, e in enumerate(sweep.episodes)}
    return sorted(rows, key=lambda r: order[r["episode_id"]])


def _count_row(run: SweepRun, row: dict, bar):
    run.ran += 1
    run.errors += row.get("status") != "ok"
    if bar is not None:
        bar.update(1)
        bar.set_postfix(errors=run.errors, refresh=False)


def _cost_rank(spec: EpisodeSpec):
    """The order episodes are submitted in: the slow BA-FRS ones first, so the pool does not end on one of them."""
    return {"bafrs": 0, "bayes": 1, "frs": 2}.get(spec.predictor, 3)


def _drain(executor, jobs: list, on_row):
    """Submit every job, hand each row to `on_row` as its future completes."""
    pending = {executor.submit(run_episode, job) for job in jobs}
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                on_row(fut.result())   # run_episode catches episode errors; this raises only if the worker died
    except BaseException:
        for fut in pending:
            fut.cancel()
        raise


@contextmanager
def sigterm_as_interrupt():
    """A context in which SIGTERM raises KeyboardInterrupt in the main thread, as SIGINT does (elsewhere: no
    change), so a terminated sweep stops the same clean way as an interrupted one."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")
    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@contextmanager
def _executor(workers: int | None, scheduler, threads: int | None):
    """(a concurrent.futures executor, Numba threads per episode): a local spawn-context process pool, or
    the executor of a dask.distributed Client connected to `scheduler`."""
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError:
            raise SweepError("--scheduler needs dask.distributed: pip install 'safeplan[cluster]'") from None
        own = not hasattr(scheduler, "get_executor")
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT) if own else scheduler
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc})") from None
        try:
            yield client.get_executor(), int(threads or 1)
        finally:
            if own:
                client.close()
        return
    from concurrent.futures import ProcessPoolExecutor

    n = int(workers or os.cpu_count() or 1)
    n_threads = int(threads or 1)
    with thread_env(n_threads):
        pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=init_local_worker, initargs=(n_threads, os.getpid()))
        try:
            yield pool, n_threads
        except BaseException:
            _stop_pool(pool)
            raise
        else:
            pool.shutdown(wait=True)


def _stop_pool(pool, grace: float = 5.0):
    """End a local pool now: pending episodes cancelled, running workers terminated (killed after `grace` s)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    deadline = time.monotonic() + grace
    for p in processes:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(1.0)


def _write_manifest(sweep: Sweep, folder):
    """OUT/sweep.toml (a copy of the sweep file) and OUT/episodes.json (what every id stands for)."""
    import json
    out = folder.path
    src = Path(sweep.path)
    folder.record(SWEEP_COPY, EPISODES_FILE)
    if src.is_file():
        (out / SWEEP_COPY).write_bytes(src.read_bytes())
    manifest = {"sweep": sweep.name, "source": sweep.path, "columns": sweep.columns,
                "axis_columns": list(sweep.axis_columns),
                "episodes": {e.episode_id: {"scenario": e.scenario, "source": e.source, "seed": e.seed,
                                            "predictor": e.predictor, "planner": e.planner,
                                            "overrides": [list(o) for o in e.overrides], "params": e.params}
                             for e in sweep.episodes}}
    (out / EPISODES_FILE).write_text(json.dumps(manifest, indent=1, default=str))
