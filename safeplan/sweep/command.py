"""`safeplan sweep SWEEP.toml --out DIR ...` (also `python -m safeplan.sweep`): argument parsing and the handler;
the work is `load_sweep` and `run_sweep`."""
from __future__ import annotations

import json
import os
import sys

from ..errors import SafeplanError
from .load import load_sweep
from .options import positive_int, scheduler_address
from .results import RESULTS_FILE
from .runner import run_sweep


def add_sweep_parser(subparsers):
    """Add `safeplan sweep SWEEP.toml --out DIR [--workers N] [--scheduler ADDRESS] [--resume] [--force]`."""
    p = subparsers.add_parser(
        "sweep", help="run every combination of a sweep file (scenarios x predictors x planners x ...)",
        description="Run a sweep: every combination of the scenarios and axes in SWEEP.toml is one closed-loop "
                    "episode. Rows are appended to DIR/results.csv as episodes finish; at the end DIR/summary.md, "
                    "DIR/summary.csv and DIR/figures/ hold the per-group means with 95 % confidence intervals and "
                    "the plots against delta and prior. DIR/sweep-manifest.json lists the files the sweep wrote "
                    "(the only ones --force removes); DIR/sweep.lock keeps a second sweep out while it runs. "
                    "See docs/guide/sweeps.md for the file format.")
    p.add_argument("sweep_file", metavar="SWEEP.toml", help="the sweep file (e.g. sweeps/tiny.toml), or the name of a "
                   "shipped sweep (tiny, readme)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be empty, unless --resume or "
                   "--force)")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="local worker processes, at least 1 (default: the number of cores)")
    p.add_argument("--scheduler", type=scheduler_address, default=None, metavar="ADDRESS",
                   help="run on a Dask cluster instead (tcp://host:8786; needs safeplan[cluster])")
    p.add_argument("--threads", type=positive_int, default=None, metavar="T",
                   help="Numba threads per episode, at least 1 (default 1: one episode per core)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--resume", action="store_true",
                      help="continue the same sweep in DIR: keep its complete rows, run the missing episodes")
    mode.add_argument("--force", action="store_true",
                      help="remove the files a sweep wrote in DIR (listed in its manifest; nothing else) and "
                           "start again")
    p.add_argument("--save-episodes", action="store_true", help="also save every episode log as "
                   "DIR/episodes/<id>.npz")
    p.add_argument("--limit", type=positive_int, default=None, metavar="K",
                   help="run at most K (>= 1) of the missing episodes")
    p.add_argument("--dry-run", action="store_true", help="check the sweep file and list its episodes; run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=sweep_command, handler=sweep_command)
    return p


def sweep_command(args) -> int:
    """The handler of `safeplan sweep` (see add_sweep_parser); returns the exit code."""
    try:
        sweep = load_sweep(args.sweep_file)
        if args.dry_run:
            print(f"{sweep.path}: {len(sweep)} episodes over {len(sweep.scenarios)} scenarios")
            for e in sweep.episodes:
                shown = ", ".join(f"{k}={json.dumps(v, default=str)}" for k, v in e.params.items() if v is not None)
                print(f"  {e.episode_id}  {e.scenario}  {e.predictor}+{e.planner}  seed {e.seed}  {shown}")
            return 0
        run = run_sweep(sweep, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                        force=args.force, progress=not args.no_progress, threads=args.threads,
                        save_episodes=args.save_episodes, limit=args.limit)
    except SafeplanError as exc:
        print(f"safeplan sweep: {exc}", file=sys.stderr)
        return 2
    where = run.out / RESULTS_FILE
    if run.rejected:
        lines = "; ".join(f"line {n}: {why}" for n, why, _ in run.rejected[:5])
        print(f"safeplan sweep: {len(run.rejected)} incomplete or broken rows of {where} were moved to "
              f"{run.out / 'results-rejected.csv'} and their episodes run again ({lines})", file=sys.stderr)
    if run.interrupted:
        print(f"interrupted: {run.ran} episodes written to {where}; run again with --resume to finish",
              file=sys.stderr)
        return 130
    rate = f", {run.episodes_per_minute:.1f} episodes/min" if run.ran else ""
    print(f"{sweep.name}: {run.ran} episodes run ({run.errors} errors), {run.skipped} already done, "
          f"{run.wall_time:.0f} s{rate}; results in {where}, summary in {run.out / 'summary.md'}")
    return 1 if run.errors else 0


def exit_quietly_on_broken_pipe() -> int:
    """After a BrokenPipeError on stdout (`... | head`): point stdout at /dev/null so the interpreter's final
    flush does not fail again, and return the exit status of a process ended by SIGPIPE (141)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 141


def main(argv=None) -> int:
    """`python -m safeplan.sweep SWEEP.toml --out DIR ...`: the same as `safeplan sweep`."""
    import argparse
    parser = argparse.ArgumentParser(prog="python -m safeplan.sweep")
    sub = parser.add_subparsers(dest="command", required=True)
    add_sweep_parser(sub)
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    from .runner import sigterm_as_interrupt
    try:
        with sigterm_as_interrupt():
            code = args.handler(args)
            sys.stdout.flush()
        return code
    except BrokenPipeError:
        return exit_quietly_on_broken_pipe()
    except KeyboardInterrupt:
        print("safeplan sweep: interrupted", file=sys.stderr)
        return 130
