"""The results table OUT/results.csv: one row per episode, appended and flushed as each finishes.

`scan_results` reads it back for `--resume`: only complete, parsable rows count as done; a row cut short (a
kill while writing), a row with the wrong number of fields or unparsable values, and a second row of the same
episode are moved out of the table into OUT/results-rejected.csv (kept, never deleted) and their episodes run
again. `row_problem` is the check, shared with `safeplan.summary.read_results`.
"""
from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from .spec import SweepError

RESULTS_FILE = "results.csv"
REJECTED_FILE = "results-rejected.csv"
EPISODES_FILE = "episodes.json"
_ID = re.compile(r"^[0-9a-f]{16}$")
_STATUSES = ("ok", "error")
#: Columns every row must have as numbers (the last ones written: a row cut short lacks them).
_NUMERIC = ("seed", "wall_time", "cpu_time")


def row_problem(fields: list, columns: list) -> str | None:
    """Why a results row (its fields, as strings) is not a complete row of a table with `columns`; None if it is."""
    if len(fields) != len(columns):
        return f"{len(fields)} fields, the table has {len(columns)}"
    row = dict(zip(columns, fields))
    if "episode_id" in row and not _ID.match(row["episode_id"]):
        return f"episode_id {row['episode_id'][:40]!r} is not 16 hex digits"
    if "status" in row and row["status"] not in _STATUSES:
        return f"status {row['status'][:40]!r} is not one of {_STATUSES}"
    for name in _NUMERIC:
        if name in row:
            try:
                float(row[name])
            except ValueError:
                return f"{name} {row[name][:40]!r} is not a number"
    return None


@dataclass
class ResultsScan:
    """What `scan_results` found: the ids of complete rows, and the rejected ones (line, reason, raw text)."""

    done: set = field(default_factory=set)
    rejected: list = field(default_factory=list)

    def describe(self, limit: int = 5) -> str:
        """One line per rejected row (at most `limit`)."""
        lines = [f"line {n}: {why}" for n, why, _ in self.rejected[:limit]]
        if len(self.rejected) > limit:
            lines.append(f"... and {len(self.rejected) - limit} more")
        return "; ".join(lines)


def scan_results(results: Path, columns: list, rejected_to: Path | None = None) -> ResultsScan:
    """The episodes already done in a results CSV (see the module docstring).

    Parameters
    ----------
    results : the CSV; missing or empty means nothing done.
    columns : the sweep's columns; a header that differs raises SweepError (another sweep's table).
    rejected_to : where rejected rows are appended (default: REJECTED_FILE next to `results`); the table is then
        rewritten without them (atomically).
    """
    results = Path(results)
    if not results.exists() or results.stat().st_size == 0:
        return ResultsScan()
    text = results.read_bytes().decode("utf-8", errors="replace")
    lines = re.split(r"(?<=\n)", text)          # a row is one line (RowWriter keeps line breaks out of cells)
    if lines and lines[-1] == "":
        lines.pop()
    header = line_fields(lines[0]) if lines else []
    if header != columns:
        raise SweepError(f"{results}: its columns differ from this sweep's (it was written by another sweep "
                         f"file); choose another --out, or --force to start again")
    scan = ResultsScan()
    kept = [lines[0]]
    first_line: dict = {}
    for line_no, raw in enumerate(lines[1:], start=2):
        if raw.strip() == "":
            continue
        fields = line_fields(raw)
        problem = "not CSV" if fields is None else row_problem(fields, columns)
        if problem is None and not raw.endswith("\n"):
            problem = "cut short (no end of line)"
        if problem is None:
            eid = fields[0]
            if eid in first_line:
                problem = f"a second row of episode {eid} (the first is line {first_line[eid]})"
            else:
                first_line[eid] = line_no
        if problem is None:
            scan.done.add(fields[0])
            kept.append(raw)
        else:
            scan.rejected.append((line_no, problem, raw))
    if scan.rejected:
        _move_rejected(results, kept, scan.rejected, header,
                       Path(rejected_to) if rejected_to else results.with_name(REJECTED_FILE))
    return scan


def line_fields(line: str) -> list | None:
    """The fields of one CSV line, None if it is not one (an open quote)."""
    try:
        rows = list(csv.reader([line.rstrip("\r\n")], strict=True))
    except csv.Error:
        return None
    return rows[0] if rows else []


def read_done(results: Path, columns: list) -> set:
    """Episode ids of the complete rows of a results CSV (the others are moved out, see `scan_results`)."""
    return scan_results(results, columns).done


def _move_rejected(results: Path, kept: list, rejected: list, header: list, target: Path):
    """Append the rejected rows to `target` (with a header when new), then rewrite `results` with the rest."""
    new = not target.exists() or target.stat().st_size == 0
    with open(target, "a", newline="") as f:
        if new:
            buf = io.StringIO()
            csv.writer(buf).writerow(list(header))
            f.write(buf.getvalue())
        for _, _, raw in rejected:
            f.write(raw if raw.endswith("\n") else raw + "\n")
    tmp = results.with_name(results.name + ".tmp")
    tmp.write_text("".join(kept))
    os.replace(tmp, results)


class RowWriter:
    """Appends rows to the results CSV, one flushed line at a time."""

    def __init__(self, path: Path, columns: list):
        new = not path.exists() or path.stat().st_size == 0
        self.file = open(path, "a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=columns, extrasaction="ignore")
        if new:
            self.writer.writeheader()
            self.file.flush()

    def write(self, row: dict):
        self.writer.writerow({k: _cell(v) for k, v in row.items() if not k.startswith("_")})
        self.file.flush()

    def close(self):
        self.file.close()


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, str) and ("\n" in v or "\r" in v):
        return v.replace("\r\n", " ").replace("\n", " ").replace("\r", " ")   # one row, one line
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    return v
