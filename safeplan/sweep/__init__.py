"""Sweeps: one TOML file names scenarios and the axes to vary; every combination is one closed-loop episode.

`load_sweep(path)` reads and checks a sweep file and expands it into `EpisodeSpec`s (every scenario built and
validated up front, so a typo fails before anything runs); `run_sweep(sweep, out)` runs them on a
`concurrent.futures.ProcessPoolExecutor` (default) or on a Dask cluster (`scheduler="tcp://host:8786"`, through
`dask.distributed.Client(address).get_executor()`; dask is imported only then), and appends one CSV row per
episode to `OUT/results.csv` as each finishes (flushed), so an interrupted sweep loses nothing and `resume=True`
skips the episodes already there. Each episode has a stable id: the first 16 hex digits of the SHA-1 of the
scenario's source (the path as written in the sweep file, or a recorded window's key), its overrides and its
seed. `safeplan sweep` is the command line. The user guide (docs/guide/sweeps.md) has the file format and the
output folder's rules.

Modules: `keys` (dotted scenario keys), `spec` (Sweep, EpisodeSpec, SweepError, ids and identity), `grid` (grid
expansion), `load` (the sweep file), `worker` (one episode), `results` (the results table), `outdir` (manifest,
lock, resume and force rules), `options` (checks of numeric options and addresses), `runner` (run_sweep),
`command` (the command line).
"""
from .command import add_sweep_parser, main, sweep_command
from .grid import expand_grid, grid_axes
from .keys import (ALIASES, PLANNER_KINDS, PREDICTOR_KINDS, canonical_key, get_key, parse_key, render_key,
                   set_key)
from .load import SWEEP_DIR, find_sweep, list_sweeps, load_sweep, sweep_from_dict, sweep_identity
from .options import check_count, check_scheduler
from .outdir import LOCK_FILE, MANIFEST_FILE, FolderLock, OutputFolder, check_writable, prepare_out, read_manifest
from .results import (EPISODES_FILE, REJECTED_FILE, RESULTS_FILE, ResultsScan, RowWriter, read_done, row_problem,
                      scan_results)
from .runner import SweepRun, collect_rows, planned_files, run_sweep, sigterm_as_interrupt
from .spec import (ID_COLUMNS, STATUS_COLUMNS, TAIL_COLUMNS, EpisodeSpec, ScenarioSource, Sweep, SweepError,
                   episode_id, identity_differences)
from .worker import init_local_worker, run_episode, thread_env, watch_parent

__all__ = ["ALIASES", "PLANNER_KINDS", "PREDICTOR_KINDS", "ID_COLUMNS", "STATUS_COLUMNS", "TAIL_COLUMNS",
           "RESULTS_FILE", "REJECTED_FILE", "EPISODES_FILE", "MANIFEST_FILE", "LOCK_FILE",
           "SweepError", "ScenarioSource", "EpisodeSpec", "Sweep", "SweepRun", "ResultsScan", "FolderLock",
           "OutputFolder", "RowWriter",
           "parse_key", "set_key", "get_key", "render_key", "canonical_key", "episode_id", "identity_differences",
           "SWEEP_DIR", "find_sweep", "list_sweeps", "load_sweep", "sweep_from_dict", "sweep_identity", "grid_axes", "expand_grid",
           "run_sweep", "collect_rows", "planned_files", "run_episode", "thread_env", "init_local_worker",
           "watch_parent", "sigterm_as_interrupt", "read_done", "scan_results", "row_problem", "prepare_out",
           "read_manifest", "check_writable", "check_count", "check_scheduler",
           "add_sweep_parser", "sweep_command", "main"]
