"""Shared helpers for the benchmarks: medians of repeated runs, a printed table, --json output, and results pages.

Every benchmark prints its tables with `emit`. With `--write-docs` it also writes the results page
`docs/results/<name>.md` (`write_docs`): the command, the date, the machine (CPU model, cores, Python, numpy and
numba versions, load average) and every table the run emitted, so measured numbers always come with how, when
and where they were measured.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shlex
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RESULTS_DIR = REPO / "docs" / "results"

LOAD_AT_START = os.getloadavg()[0] if hasattr(os, "getloadavg") else None

# every table emitted in this process, in order: (title, rows, meta); `write_docs` puts them on the page
EMITTED: list = []


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per case (the median is reported)")
    add_docs_option(p)
    return p


def add_docs_option(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add `--write-docs [DIR]` to a parser: write the results page into DIR (default docs/results)."""
    p.add_argument("--write-docs", nargs="?", const=str(RESULTS_DIR), default=None, metavar="DIR",
                   help=f"also write the results page DIR/<benchmark>.md (default DIR: {RESULTS_DIR.relative_to(REPO)})")
    return p


def median_time(fn, repeats: int, warmup: int = 1):
    """Run fn `warmup` times untimed, then `repeats` times; return (median seconds, all times, last result)."""
    result = None
    for _ in range(warmup):
        result = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, result


def format_cell(v) -> str:
    """One table cell: floats to 4 significant digits, None as empty, '|' escaped for Markdown."""
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v).replace("|", "\\|")


def markdown_table(rows: list[dict]) -> list[str]:
    """Rows (dicts; the first row's keys are the columns) as the lines of an aligned Markdown table."""
    cols = list(rows[0].keys())
    cells = [[format_cell(r.get(c)) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(cols, widths)) + " |",
             "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    lines += ["| " + " | ".join(v.ljust(w) for v, w in zip(row, widths)) + " |" for row in cells]
    return lines


def emit(title: str, rows: list[dict], as_json: bool, meta: dict | None = None) -> None:
    """Print rows (dicts with the same keys) as an aligned table, or as JSON with --json; remember them for
    `write_docs`."""
    EMITTED.append((title, rows, dict(meta or {})))
    if as_json:
        json.dump({"benchmark": title, "meta": meta or {}, "rows": rows}, sys.stdout, indent=2, default=float)
        print()
        return
    if not rows:
        print(f"{title}: no rows")
        return
    print(f"## {title}")
    if meta:
        print("  " + ", ".join(f"{k}={v}" for k, v in meta.items()))
    print("\n".join(markdown_table(rows)))


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo on Linux, else `platform.processor()`), or 'unknown'."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info() -> dict:
    """What the results depend on: CPU model, logical cores, OS, Python, numpy and numba versions, Numba threads,
    and the 1-minute load average when the benchmark started and ended (other work on the machine slows wall
    times)."""
    info = {"CPU": cpu_model(), "logical cores": os.cpu_count(), "OS": platform.platform(),
            "Python": platform.python_version()}
    for mod in ("numpy", "numba"):
        try:
            info[mod] = __import__(mod).__version__
        except ImportError:
            info[mod] = "not installed"
    try:
        import numba
        info["Numba threads"] = numba.get_num_threads()
    except ImportError:
        pass
    if LOAD_AT_START is not None:
        info["load average (1 min), start / end"] = f"{LOAD_AT_START:.2f} / {os.getloadavg()[0]:.2f}"
    return info


# environment variables that change how fast a benchmark runs; shown in front of the command when set
THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "NUMBA_THREADING_LAYER", "OMP_NUM_THREADS")


def command_line(argv=None) -> str:
    """The command that ran this benchmark, with the script's path relative to the repository and the thread
    settings of the environment (`THREAD_VARIABLES`) in front."""
    argv = list(sys.argv if argv is None else argv)
    script = Path(argv[0]).resolve() if argv else None
    if script is not None and script.is_file():
        try:
            argv[0] = str(script.relative_to(REPO))
        except ValueError:
            argv[0] = script.name
    env = [f"{k}={shlex.quote(os.environ[k])}" for k in THREAD_VARIABLES if k in os.environ]
    return " ".join(env + ["python"] + [shlex.quote(a) for a in argv])


def results_page(name: str, tables: list, description: str | None = None, command: str | None = None,
                 date: datetime.datetime | None = None, machine: dict | None = None) -> str:
    """The Markdown text of a results page.

    Parameters
    ----------
    name : str
        The benchmark's name (the page's title unless the first table gives one).
    tables : list of (title, rows, meta)
        rows: a list of dicts with the same keys (one table row each), or a Markdown table (str) the script
        formatted itself; meta: the run's settings (dict).
    description : str, optional
        What the benchmark measures (e.g. the script's docstring), shown under the tables.
    command, date, machine
        Default: this process's command line, the current UTC time, `machine_info()`.

    Returns
    -------
    str
        The page: title, a table of command / date / machine, then every table with its settings.
    """
    command = command_line() if command is None else command
    date = datetime.datetime.now(datetime.timezone.utc) if date is None else date
    machine = machine_info() if machine is None else machine
    lines = [f"# {name}", "",
             "Written by the benchmark itself (`--write-docs`); run the command again to update this page.", "",
             "| | |", "|---|---|",
             f"| command | `{command}` |",
             f"| date | {date.strftime('%Y-%m-%d %H:%M UTC')} |"]
    lines += [f"| {k} | {format_cell(v)} |" for k, v in machine.items()]
    for title, rows, meta in tables:
        lines += ["", f"## {title}", ""]
        if meta:
            lines += ["Settings: " + ", ".join(f"`{k}={v}`" for k, v in meta.items()), ""]
        if isinstance(rows, str):                   # a table the script formatted itself
            lines.append(rows)
        else:
            lines += markdown_table(rows) if rows else ["(no rows)"]
    if description:
        lines += ["", "## What is measured", "", description.strip()]
    return "\n".join(lines) + "\n"


def write_docs(args, name: str, tables: list | None = None, description: str | None = None) -> Path | None:
    """With `--write-docs`, write `DIR/<name>.md` from `tables` (default: every table `emit` printed in this
    process); `description` defaults to the running script's docstring. Without the flag, do nothing.

    Returns the page's path, or None when the flag was not given.
    """
    out = getattr(args, "write_docs", None)
    if not out:
        return None
    if description is None:
        description = getattr(sys.modules.get("__main__"), "__doc__", None)
    path = Path(out) / f"{name}.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(results_page(name, EMITTED if tables is None else tables, description))
    print(f"wrote {path}", file=sys.stderr)
    return path
