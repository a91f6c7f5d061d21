"""Reading a sweep's results table (complete rows only) and naming the files the summary writes."""
from __future__ import annotations

import json
from pathlib import Path

from ..errors import SafeplanError

#: Columns read as text whatever they look like (an all-digit episode id is still an id, not a number).
TEXT_COLUMNS = ("episode_id", "scenario", "predictor", "planner", "worker", "status", "end_reason")


def _parse(text: str):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    if text[0] in "[{":
        try:
            return json.loads(text)
        except ValueError:
            return text
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def read_results(path) -> list:
    """The rows of a results CSV, values typed (None for empty cells).

    Parameters
    ----------
    path : str or os.PathLike
        A results CSV, or a sweep's output folder (its results.csv is read).

    Returns
    -------
    list of dict
        One dict per complete row (`safeplan.sweep.row_problem`), column name to value, each episode once (its
        first row).

    Raises
    ------
    SafeplanError
        When there is no results file.

    Warns
    -----
    UserWarning
        Naming the line of every row left out.
    """
    import warnings

    from ..sweep.results import RESULTS_FILE, line_fields, row_problem
    p = Path(path)
    if p.is_dir():
        p = p / RESULTS_FILE
    if not p.is_file():
        raise SafeplanError(f"{p}: no results file (run `safeplan sweep` first)")
    rows, seen, skipped = [], set(), []
    lines = p.read_text(errors="replace").splitlines()     # one row per line (see safeplan.sweep.results)
    header = (line_fields(lines[0]) or []) if lines else []
    for line_no, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line_fields(line)
        problem = "not CSV" if fields is None else row_problem(fields, header)
        if problem is None and fields[0] in seen:
            problem = f"a second row of episode {fields[0]}"
        if problem is not None:
            skipped.append(f"line {line_no}: {problem}")
            continue
        seen.add(fields[0])
        rows.append({k: v if k in TEXT_COLUMNS else _parse(v) for k, v in zip(header, fields)})
    if skipped:
        warnings.warn(f"{p}: {len(skipped)} rows left out ({'; '.join(skipped[:5])})", stacklevel=2)
    return rows


def summary_files(scenarios, axes) -> list:
    """Every file (relative to OUT) `write_summary` may write for a sweep of these scenario labels and axis
    columns: summary.csv, summary.md and the figures."""
    names = ["summary.csv", "summary.md", "figures/rates.png", "figures/recorded.png"]
    names += [_figure_name(s, x) for s in scenarios for x in ("delta", "prior") if x in axes]
    return names


def _figure_name(scenario: str, axis: str) -> str:
    return f"figures/{scenario}_vs_{axis}.png"


def axis_columns(out) -> list:
    """The sweep's axis columns (beyond scenario, predictor and planner), from OUT/episodes.json."""
    p = Path(out) / "episodes.json"
    if not p.is_file():
        return []
    return list(json.loads(p.read_text()).get("axis_columns", []))
