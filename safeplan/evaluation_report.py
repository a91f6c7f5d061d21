"""The report of the leave-one-scene-out evaluation (`safeplan.evaluation`): Markdown tables, figure, results page.

The results page is rewritten from the numbers; a hand-written section that starts with the heading
NOTES_HEADING ("## Reading the numbers") in the page already there is kept at its end.
"""
from __future__ import annotations

import platform
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

#: the heading of the page's hand-written section, which `write_results_page` keeps
NOTES_HEADING = "## Reading the numbers"


def results_table(results: dict) -> str:
    """Markdown tables: pooled coverage and mean area per look-ahead for every predictor, then the worst scene."""
    kinds = list(results)
    look = results[kinds[0]]["pooled"]["lookahead"][1:]
    head = "| predictor | " + " | ".join(f"{t:.1f} s" for t in look) + " |"
    sep = "|---|" + "---|" * len(look)
    lines = ["Pooled coverage over the test scenes (95 % Wilson interval):", "", head, sep]
    for k in kinds:
        p = results[k]["pooled"]
        lines.append(f"| {k} | " + " | ".join(f"{c:.3f} [{lo:.3f}, {hi:.3f}]" for c, lo, hi in
                                               zip(p["coverage"][1:], p["wilson_lo"][1:], p["wilson_hi"][1:])) + " |")
    lines += ["", "Lowest coverage of any single test scene:", "", head, sep]
    for k in kinds:
        sc = results[k]["scenes"]
        worst = np.min([sc[s]["coverage"][1:] for s in sc], axis=0)
        which = [min(sc, key=lambda s, j=j: sc[s]["coverage"][j + 1]) for j in range(len(look))]
        lines.append(f"| {k} | " + " | ".join(f"{w:.3f} ({s})" for w, s in zip(worst, which)) + " |")
    lines += ["", "Mean area of the calibrated sets (m²), pooled:", "", head, sep]
    for k in kinds:
        lines.append(f"| {k} | " + " | ".join(f"{a:.2f}" for a in results[k]["pooled"]["area_mean"][1:]) + " |")
    lines += ["", ("Fitted model and margins per test scene (speed m/s, sigma rad, P(rational), margin at the "
                   "last look-ahead m, calibration samples):"), "",
              ("| predictor | test scene | speed | sigma | P(rational) | margin | n | CPU s (calibrate, "
               "evaluate) |"), "|---|---|---|---|---|---|---|---|"]
    for k in kinds:
        for s, c in results[k]["calibrations"].items():
            cpu = results[k]["cpu_seconds"][s]
            lines.append(f"| {k} | {s} | {c['speed']:.2f} | {c['sigma']:.3f} | {c['prior'][0]:.3f} | "
                         f"{c['margins'][-1]:.2f} | {c['n_calibration']} | {cpu[0]:.0f}, {cpu[1]:.0f} |")
    lines += deciding_table(results, look)
    return "\n".join(lines) + "\n"


def deciding_table(results: dict, look) -> list:
    """Markdown lines: for calibrations with coverage "every_group", the training scene whose own conformal
    quantile is the margin at each look-ahead ("k tied" when k scenes share it; with the number of groups and
    the samples of the smallest)."""
    rows = []
    for k, res in results.items():
        for s, c in res["calibrations"].items():
            groups, q = c.get("groups", []), c.get("group_margins", [])
            if not groups:
                continue
            q = np.asarray(q, dtype=float)
            top = q >= q.max(axis=0) - 1e-12
            which = [groups[int(np.argmax(col))] if col.sum() == 1 else f"{int(col.sum())} tied"
                     for col in top.T][1:]
            rows.append(f"| {k} | {s} | {len(groups)}, {min(c['group_samples'])} | " + " | ".join(which) + " |")
    if not rows:
        return []
    return ["", ("Training scene whose own conformal quantile is the margin (coverage every_group: the margin is "
                 "the largest of the training scenes' quantiles; groups, samples of the smallest):"), "",
            "| predictor | test scene | groups, n min | " + " | ".join(f"{t:.1f} s" for t in look) + " |",
            "|---|---|---|" + "---|" * len(look)] + rows


def plot_results(evaluations: dict, path, title: str = "") -> Path:
    """Coverage (with Wilson intervals) and mean area against look-ahead, one line per entry of `evaluations`
    ({label: evaluation}); written to `path` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for label, ev in evaluations.items():
        t = np.asarray(ev["lookahead"][1:])
        c = np.asarray(ev["coverage"][1:])
        lo, hi = np.asarray(ev["wilson_lo"][1:]), np.asarray(ev["wilson_hi"][1:])
        a1.errorbar(t, c, yerr=[np.maximum(c - lo, 0.0), np.maximum(hi - c, 0.0)], marker="o", capsize=3,
                    label=label)
        a2.plot(t, ev["area_mean"][1:], marker="o", label=label)
    a1.set_xlabel("look-ahead (s)")
    a1.set_ylabel("coverage")
    a1.set_ylim(0.8, 1.005)
    a1.axhline(0.95, color="k", lw=0.8, ls="--")
    a2.set_xlabel("look-ahead (s)")
    a2.set_ylabel("mean set area (m²)")
    a2.set_yscale("log")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _machine() -> str:
    import os
    return f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, {platform.system()}"


def write_results_page(results: dict, path, command: str, figure: str | None = None) -> Path:
    """The results page (Markdown): command, date, machine and the tables, then the section NOTES_HEADING of the
    page already at `path` (hand-written; kept as it is)."""
    path = Path(path)
    notes = ""
    if path.exists():
        old = path.read_text()
        if NOTES_HEADING in old:
            notes = old[old.index(NOTES_HEADING):]
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# Prediction on real people: leave one scene out (ETH/UCY)", "",
             f"Command: `{command}`  ", f"Date: {datetime.now(UTC).strftime('%Y-%m-%d %H:%M UTC')}  ",
             f"Machine: {_machine()}", "",
             ("Every predictor is calibrated with `reach.calibrate` (alpha = 0.05, history 3.2 s, look-aheads every "
              "0.4 s to 3.2 s) on the recordings other than the test scene, and evaluated on the test scene. "
              "See `docs/guide/real_people.md` for the protocol."), ""]
    if figure:
        lines += [f"![coverage and area against look-ahead]({figure})", ""]
    coverage = sorted({c.get("coverage", "pooled") for r in results.values() for c in r["calibrations"].values()})
    if coverage == ["every_group"]:
        lines += [("The margins are calibrated with coverage `every_group` (the largest of the training scenes' "
                   "own conformal quantiles per look-ahead; `docs/guide/real_people.md`, \"Calibrating for a new "
                   "scene\")."), ""]
    lines.append(results_table(results))
    if notes:
        lines += [notes.rstrip("\n"), ""]
    path.write_text("\n".join(lines))
    return path


