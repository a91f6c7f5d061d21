"""Writing a sweep summary (OUT/summary.csv, OUT/summary.md, OUT/figures/) and `python -m safeplan.summary`."""
from __future__ import annotations

import csv
import sys
from pathlib import Path

from ..errors import SafeplanError
from .read import _figure_name, axis_columns, read_results
from .stats import BEGIN, END, SUMMARY_METRICS, summarize
from .figures import plot_against, plot_rates, plot_recorded
from .tables import _group_value, _is_recorded, closed_loop_tables, recorded_tables

def summary_markdown(rows, axes, figures=()) -> str:
    """The Markdown of the comparison tables (closed loop per scenario, recorded pedestrians) and figure links."""
    ok = [r for r in rows if r.get("status") == "ok"]
    errors = [r for r in rows if r.get("status") != "ok"]
    parts = [f"{len(ok)} episodes ({len(errors)} errors); cells are mean [95 % CI]: Wilson for rates, Student t for "
             f"means (none with one episode); time to goal over the successful episodes only."]
    closed = closed_loop_tables(rows, axes)
    if closed:
        parts.append("#### Scenarios\n\n" + closed)
    rec = recorded_tables(rows)
    if rec:
        parts.append("#### Recorded pedestrians (ETH/UCY)\n\n" + rec)
    if figures:
        parts.append("#### Figures\n\n" + "\n".join(f"![{Path(f).stem}](figures/{Path(f).name})" for f in figures))
    if errors:
        parts.append("#### Errors\n\n" + "\n".join(f"- {r['episode_id']} {r['scenario']} {r['predictor']}+"
                                                  f"{r['planner']}: {r.get('error')}" for r in errors[:20]))
    return "\n\n".join(parts) + "\n"


def write_summary(out, figures: bool = True) -> dict:
    """Write OUT/summary.csv, OUT/summary.md and OUT/figures/*.png from OUT/results.csv.

    Parameters
    ----------
    out : str or os.PathLike
        A sweep's output folder.
    figures : bool
        Also draw the figures.

    Returns
    -------
    dict
        "csv" and "markdown" (paths), "figures" (list of paths) and "text" (the Markdown written).

    Raises
    ------
    SafeplanError
        When the folder has no results file.
    """
    out = Path(out)
    rows = read_results(out)
    axes = axis_columns(out)
    by = ["scenario", "predictor", "planner"] + [a for a in axes if a not in ("predictor", "planner")]
    groups = summarize(rows, by)
    with open(out / "summary.csv", "w", newline="") as f:
        cols = by + ["episodes", "errors"] + [f"{m}_{s}" for m in SUMMARY_METRICS for s in ("mean", "lo", "hi", "n")]
        w = csv.writer(f)
        w.writerow(cols)
        for g in groups:
            w.writerow([_group_value(g.get(c)) if isinstance(g.get(c), (list, dict)) else
                        ("" if g.get(c) is None else g.get(c)) for c in by] + [g["episodes"], g["errors"]]
                       + [("" if g[m][s] is None else g[m][s]) for m in SUMMARY_METRICS
                          for s in ("mean", "lo", "hi", "n")])
    made = []
    if figures:
        fig_dir = out / "figures"
        scenarios = [s for s in dict.fromkeys(r["scenario"] for r in rows) if not _is_recorded(s)]
        p = plot_rates(rows, fig_dir / "rates.png", axes=[a for a in axes if a not in ("predictor", "planner")])
        if p:
            made.append(p)
        for s in scenarios:
            for x in ("delta", "prior"):
                if x in axes:
                    p = plot_against(rows, x, s, out / _figure_name(s, x))
                    if p:
                        made.append(p)
        p = plot_recorded(rows, fig_dir / "recorded.png")
        if p:
            made.append(p)
    md = summary_markdown(rows, [a for a in axes if a not in ("predictor", "planner")], made)
    (out / "summary.md").write_text(md)
    return {"csv": out / "summary.csv", "markdown": out / "summary.md", "figures": made, "text": md}


def update_markdown(doc, text: str, figure_prefix: str = "") -> Path:
    """Replace the text between BEGIN and END markers in a Markdown file.

    Parameters
    ----------
    doc : str or os.PathLike
        The Markdown file; it must contain the BEGIN and END markers.
    text : str
        The new text between them.
    figure_prefix : str
        Replaces "figures/" at the start of every figure link in `text`.

    Returns
    -------
    pathlib.Path
        The file written (only the text between the markers changes).

    Raises
    ------
    SafeplanError
        When the file lacks the markers (nothing is written).
    """
    doc = Path(doc)
    body = doc.read_text() if doc.exists() else ""
    if BEGIN not in body or END not in body:
        raise SafeplanError(f"{doc}: no {BEGIN} ... {END} markers to put the tables between")
    if figure_prefix:
        text = text.replace("](figures/", f"]({figure_prefix}")
    head, rest = body.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    doc.write_text(head + BEGIN + "\n" + text.rstrip() + "\n" + END + tail)
    return doc


def main(argv=None) -> int:
    """`python -m safeplan.summary OUT [--update DOC.md --figures-to DIR]`: re-make a sweep's summary."""
    import argparse
    import shutil
    ap = argparse.ArgumentParser(prog="python -m safeplan.summary", description=main.__doc__)
    ap.add_argument("out", help="a sweep's output folder (with results.csv)")
    ap.add_argument("--update", metavar="DOC.md", help="put the tables between the sweep-tables markers of DOC.md")
    ap.add_argument("--figures-to", metavar="DIR", help="copy the figures here (links in DOC.md point there)")
    args = ap.parse_args(argv)
    try:
        res = write_summary(args.out)
        if args.update:
            prefix = ""
            if args.figures_to:
                dest = Path(args.figures_to)
                dest.mkdir(parents=True, exist_ok=True)
                for f in res["figures"]:
                    shutil.copy(f, dest / Path(f).name)
                prefix = str(Path(args.figures_to).resolve().relative_to(Path(args.update).resolve().parent)) + "/"
            update_markdown(args.update, res["text"], prefix)
    except SafeplanError as exc:
        print(f"safeplan summary: {exc}", file=sys.stderr)
        return 2
    print(res["text"])
    return 0
