"""The closed loop on recorded pedestrians with calibrated predictions (ETH/UCY test scenes, leave one scene out).

The sweep `recorded_loop` (safeplan/sweeps/recorded_loop.toml) runs 20 windows of the five test scenes (4 of
each: biwi_eth, biwi_hotel, crowds_zara01, crowds_zara02, and 2 of each of students001 and students003 for univ),
chosen by the library's window selection (`safeplan.recorded.find_windows`: the best 4 of each recording, the
window of the earlier 6-window sweeps first). Each window runs with the speed-band BA-FRS (`bafrs:band`) and the
constant-velocity predictor calibrated on the other scenes (`safeplan calibrate --train loso:SCENE --predictor
KIND --horizon 1.6`, files in safeplan/sweeps/calibrations/), so the window's people were never seen by its
calibration, with the NLP and the spline planner; `recorded_loop_refs` adds the full FRS calibrated the same way
and the uncalibrated BA-FRS of the windows' own settings (model around the last observed heading, sigma 0.3 rad,
90th-percentile speed, predictions 1.5 s ahead). Episodes last 12 s: 2.1 times the straight-line time of the
5.7 m from the start to the goal disk at the robot's 1 m/s (`--free-space` measures each planner's time without
people on every window).

`recorded_loop_every_group` and `recorded_loop_every_group_refs` run the same windows with the every_group
calibrations (safeplan/sweeps/calibrations/every_group/: cv and bafrs:band; frs and bayes), and their `_lead_in`
variants with a 1.5 s lead-in (people who appear in the recording after t0 - 1 s walk into view at their first
velocity first; `safeplan.recorded.window_scenarios(lead_in=...)`). A row's calibration is "LOSO pooled" or
"LOSO every_group" (the `coverage` of its calibration file) or "none", and its lead-in a column of its own, so
folders of all these sweeps pool into one page without mixing them; configurations run on the same windows with
and without the lead-in get a table side by side.

The tables: per predictor x calibration x horizon x planner x lead-in, success (goal reached without contact), collisions of any kind
and with the robot moving (> 0.05 m/s at the first contact), minimum distance, time to goal (successful episodes)
and coverage of the true positions, with 95 % Wilson intervals for rates and Student t intervals for means
(`safeplan.summary`); the issue-12 targets (no collision while moving, collisions in at most 10 % of windows,
success at least 70 %) checked per row, and the collision target again without the contacts with people who had
been in view for less than 1 s (people who appear next to the robot where the recording starts to annotate
them); the same sweep run by the code before (`--before DIR`); the 6-window rows of the earlier page; per scene;
and, from the saved episodes, why targets are missed: the plan statuses over all replans, and for every
collision the robot's speed at contact, the plan status of the replan before it, whether the colliding person
was predicted then and the contact point was inside that prediction, and how long the person had been in view.

    safeplan sweep recorded_loop --out out/recorded-loop --workers 1 --save-episodes
    safeplan sweep recorded_loop_refs --out out/recorded-loop-refs --workers 1 --save-episodes
    python benchmarks/recorded_closed_loop.py --sweep recorded_loop recorded_loop_refs --from out/recorded-loop \
        out/recorded-loop-refs --before out/recorded-loop-before --free-space --write-docs

`--run DIR` runs (or resumes) the sweep into DIR first, with episodes saved. `--add-section NAME` writes the rows
of the folders as a labelled section of the existing page (replacing that section, or added before "What is
measured"), keeps the rest of the page as it is, and lists those rows in the page's first table beside its own
(`_page_sections`).
"""
from __future__ import annotations

import json
import os
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import REPO, add_docs_option, write_docs
from _page_sections import (
    SECTION_END,
    SECTION_START,
    SECTIONS,
    beside_page_rows,
    insert_section,
    section_text,
)
from _recorded_compare import before_after_table, lead_in_table
from _recorded_episodes import UNSEEN, diagnosis
from _recorded_rows import (
    calibration_kind,
    calibration_label,
    key_of,
    order,
    order_key,
    read_rows,
    window_base,
    with_method,
)

from safeplan.summary.stats import MOVING, summarize, wilson_ci
from safeplan.summary.tables import _cell, markdown_table

SWEEP = "recorded_loop"
#: what the tests read from here (the names of _page_sections and _recorded_rows as they were)
__all__ = ["SECTIONS", "SECTION_END", "SECTION_START", "before_after_table", "beside_page_rows", "calibration_kind",
           "insert_section", "lead_in_table", "main", "order_key", "section_text", "with_method"]
METRICS = ("success", "collision", "collision_moving", "min_distance", "time_to_goal", "path_length", "coverage")
FIGURE = REPO / "docs" / "results" / "figures" / "recorded_closed_loop.png"
#: The first table of this page as written on 2026-12-15 03:29 UTC: the 6 windows of `recorded_exit` (one per
#: recording, the #0 windows of `recorded_loop`), run by the code of then (commit fb291ef).
TODAY = """\
| predictor | calibration | horizon | planner | n | success | collision | collision (robot moving) | min_distance (m) | time_to_goal (s) | path_length (m) | coverage |
|---|---|---|---|---|---|---|---|---|---|---|---|
| cv | LOSO | 1.6 | nlp | 6 | 67 % [30, 90] | 17 % [3, 56] | 17 % [3, 56] | 0.785 [0.448, 1.12] | 7.89 [6.52, 9.26] | 7.13 [4.83, 9.43] | 95 % [94, 97] |
| cv | LOSO | 1.6 | spline | 6 | 33 % [10, 70] | 17 % [3, 56] | 17 % [3, 56] | 0.95 [0.484, 1.42] | 10.9 [7.52, 14.3] | 8.08 [5.14, 11] | 96 % [94, 98] |
| cv | LOSO | 3.2 | nlp | 6 | 50 % [19, 81] | 50 % [19, 81] | 17 % [3, 56] | 0.705 [0.341, 1.07] | 7.87 [5.02, 10.7] | 6.04 [4.09, 7.99] | 95 % [92, 97] |
| cv | LOSO | 3.2 | spline | 6 | 50 % [19, 81] | 0 % [0, 39] | 0 % [0, 39] | 0.952 [0.493, 1.41] | 10.2 [7.81, 12.7] | 8.86 [7.34, 10.4] | 96 % [94, 98] |
| bafrs | LOSO | 1.6 | nlp | 6 | 17 % [3, 56] | 50 % [19, 81] | 17 % [3, 56] | 1.09 [0.237, 1.94] | 11 | 5.22 [0, 10.8] | 92 % [81, 100] |
| bafrs | LOSO | 1.6 | spline | 6 | 0 % [0, 39] | 33 % [10, 70] | 0 % [0, 39] | 1.05 [0.376, 1.73] | - | 6.19 [0.997, 11.4] | 96 % [89, 100] |
| bafrs:band | LOSO | 1.6 | nlp | 6 | 67 % [30, 90] | 0 % [0, 39] | 0 % [0, 39] | 1.02 [0.609, 1.44] | 9.72 [8.11, 11.3] | 9.69 [8.33, 11.1] | 99 % [98, 99] |
| bafrs:band | LOSO | 1.6 | spline | 6 | 33 % [10, 70] | 17 % [3, 56] | 0 % [0, 39] | 1.22 [0.607, 1.83] | 11.4 [10.7, 12.1] | 8.03 [3.92, 12.1] | 98 % [97, 99] |
| bafrs | none | 1.5 | nlp | 6 | 83 % [44, 97] | 0 % [0, 39] | 0 % [0, 39] | 1.08 [0.814, 1.35] | 10.8 [9.97, 11.6] | 9.79 [9, 10.6] | 86 % [69, 100] |
| bafrs | none | 1.5 | spline | 6 | 0 % [0, 39] | 0 % [0, 39] | 0 % [0, 39] | 1.28 [0.75, 1.81] | - | 9.61 [8.37, 10.8] | 85 % [66, 100] |
"""


def targets_table(groups, unseen=None) -> str:
    """Whether each group meets the issue's targets: no collision while moving, collisions <= 10 %, success >= 70 %;
    with `unseen` ({group key: collisions with a person in view for less than UNSEEN s}) also the collision
    target without those contacts."""
    extra = unseen is not None
    lines = ["| predictor | calibration | horizon (s) | planner | lead-in (s) | n | no collision while moving | "
             "collisions <= 10 % | success >= 70 % |"
             + (f" collisions <= 10 %, people in view >= {UNSEEN:g} s |" if extra else ""),
             "|---|---|---|---|---|---|---|---|---|" + ("---|" if extra else "")]
    for g in groups:
        def mark(ok, stat):
            return ("yes" if ok else "**no**") + f" ({_cell(stat, 'success', ci=False)})"
        line = ("| " + " | ".join(key_of(g)) + f" | {g['episodes']} | "
                f"{mark(g['collision_moving']['mean'] == 0, g['collision_moving'])} | "
                f"{mark(g['collision']['mean'] <= 0.10, g['collision'])} | "
                f"{mark(g['success']['mean'] >= 0.70, g['success'])} |")
        if extra:
            n = g["episodes"]
            seen = round(g["collision"]["mean"] * n) - unseen.get(key_of(g), 0)
            line += f" {mark(seen <= 0.10 * n, wilson_ci(seen, n))} |"
        lines.append(line)
    return "\n".join(lines)


def end_reasons_table(rows) -> str:
    """Per group: how episodes ended (goal, collision with the robot moving / stopped, timeout)."""
    groups: dict = {}
    for r in rows:
        if r.get("status") != "ok":
            continue
        key = key_of(r)
        reason = r.get("end_reason") or ""
        if r.get("collision"):
            reason = "collision, moving" if (r.get("contact_speed") or 0.0) > MOVING else "collision, stopped"
        elif r.get("success"):
            reason = "goal"
        elif reason == "collision":
            reason = "stopped at a contact, not scored"
        else:
            reason = "timeout" if reason in ("timeout", "") else reason
        groups.setdefault(key, Counter())[reason] += 1
    kinds = ["goal", "collision, moving", "collision, stopped", "timeout"]
    kinds += sorted({k for c in groups.values() for k in c} - set(kinds))
    lines = ["| predictor | calibration | horizon (s) | planner | lead-in (s) | " + " | ".join(kinds) + " |",
             "|---|---|---|---|---|" + "---|" * len(kinds)]
    for key in sorted(groups, key=order_key):
        lines.append("| " + " | ".join(key) + " | " + " | ".join(str(groups[key].get(k, 0)) for k in kinds) + " |")
    return "\n".join(lines)


def free_space_table(sweep_name: str, windows) -> str:
    """Per planner: the time to goal (s) of every window of the sweep with its people removed (the robot alone,
    as the episodes' settings have it), min / mean / max over the windows, beside the straight-line time from the
    start to the goal disk at v_max and the episode's duration."""
    import copy

    from safeplan.metrics import compute_metrics
    from safeplan.simulate import simulate
    from safeplan.sweep import find_sweep, load_sweep
    sweep = load_sweep(find_sweep(sweep_name))
    by_planner: dict = {}
    straight, durations = [], []
    for label, src in sorted(sweep.scenarios.items()):
        if label not in windows:
            continue
        data = copy.deepcopy(src.data)
        data["humans"] = []
        rob = data["robot"]
        straight.append((float(np.hypot(rob["goal"][0] - rob["start"][0], rob["goal"][1] - rob["start"][1]))
                         - float(rob["goal_tolerance"])) / float(rob["v_max"]))
        for key, value in src.overrides:
            if key == "run.duration":
                data["run"]["duration"] = value
        durations.append(float(data["run"]["duration"]))
        for planner in ("nlp", "spline"):
            ep = simulate(data, planner=planner)
            by_planner.setdefault(planner, []).append(compute_metrics(ep)["time_to_goal"])
    lines = [("| planner | windows | straight-line time (s) | time to goal without people (s): min | mean | max | "
             "episode duration (s) | duration / mean time without people |"), "|---|---|---|---|---|---|---|---|"]
    for planner, times in by_planner.items():
        t = np.array([np.inf if x is None else x for x in times], dtype=float)
        lines.append(f"| {planner} | {len(t)} | {np.mean(straight):.2f} | {t.min():.2f} | {t.mean():.2f} | "
                     f"{t.max():.2f} | {np.mean(durations):g} | {np.mean(durations) / t.mean():.2f} |")
    return "\n".join(lines)


def calibration_table(used=None) -> str:
    """The shipped calibration files 1.6 s ahead (those of the (predictor kind, calibration label) pairs `used`,
    default all; the label as `calibration_label` gives it): fitted speed, sigma, P(rational), margins at 0.8 s
    and 1.6 s, number of calibration samples."""
    import reach
    folder = REPO / "safeplan" / "sweeps" / "calibrations"
    cals = []
    for f in folder.rglob("*.toml"):
        kind, scene = calibration_kind(f), f.stem.rsplit("-", 1)[1]
        label = calibration_label(str(f))
        if used is not None and (kind, label) not in used:
            continue
        cal = reach.Calibration.load(f)
        if f"{cal.horizon:g}" != "1.6":
            continue
        cals.append((order({"predictor": kind, "calibration": label, "horizon": cal.horizon, "planner": ""})
                     + (scene,), kind, label, scene, cal))
    lines = [("| predictor | calibration | horizon (s) | test scene | speed (m/s) | sigma (rad) | P(rational) | "
              "margin at 0.8 s (m) | margin at 1.6 s (m) | samples |"), "|---|---|---|---|---|---|---|---|---|---|"]
    for _, kind, label, scene, cal in sorted(cals, key=lambda c: c[0]):
        m = dict(zip([round(float(t), 2) for t in cal.lookaheads], cal.margins))
        lines.append(f"| {kind} | {label} | {cal.horizon:g} | {scene} | {cal.speed:.2f} | {cal.sigma:.3f} | "
                     f"{cal.prior[0]:.3f} | {m.get(0.8, float('nan')):.2f} | {m.get(1.6, float('nan')):.2f} | "
                     f"{cal.n_calibration} |")
    return "\n".join(lines)


def plot(groups, path: Path) -> Path | None:
    """Success and collision rates (95 % Wilson intervals) per predictor x calibration x planner."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    def short(g):
        cal = {"LOSO pooled": "pooled", "LOSO every_group": "every_group", "none": "uncal"}.get(g["calibration"],
                                                                                              g["calibration"])
        lead = f" lead {g['lead_in']:g}s" if g.get("lead_in") else ""
        return f"{g['predictor']} {cal} {g['horizon']:g}s{lead}\n{g['planner']}"
    labels = [short(g) for g in groups]
    x = np.arange(len(groups))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    for ax, metric, target in zip(axes, ("success", "collision", "collision_moving"), (0.7, 0.1, 0.0)):
        m = np.array([g[metric]["mean"] for g in groups])
        lo = np.array([g[metric]["lo"] for g in groups])
        hi = np.array([g[metric]["hi"] for g in groups])
        colors = [{"LOSO pooled": "tab:blue", "LOSO every_group": "tab:green"}.get(g["calibration"], "tab:gray")
                  for g in groups]
        ax.bar(x, m, yerr=[m - lo, hi - m], color=colors, capsize=3)
        ax.axhline(target, color="tab:red", ls="--", lw=1, label=f"target {target:g}")
        ax.set_xticks(x, labels, rotation=90, fontsize=7)
        ax.set_title({"collision_moving": "collision (robot moving)"}.get(metric, metric) + " rate")
        ax.legend(fontsize=7)
    axes[0].set_ylim(0, 1)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def result_tables(rows, provenance: str, figure: Path | None, durations=(12.0,)) -> list:
    """The page's (title, Markdown) tables from the rows: overall (with the figure, if given), targets, how the
    episodes ended, per scene, and from saved episodes why targets are missed, plan statuses, every collision and
    the timeouts; then the calibration files of the rows' calibrated kinds. durations: the episodes' lengths (s)."""
    by = ["predictor", "calibration", "horizon", "planner", "lead_in"]
    overall = sorted(summarize(rows, by, METRICS), key=order)
    per_scene = sorted(summarize(rows, ["scene"] + by, ("success", "collision", "collision_moving")),
                       key=lambda g: (g["scene"],) + order(g))
    windows = sorted({window_base(str(r["scenario"])) for r in rows})
    leads = sorted({float(r["lead_in"]) for r in rows} - {0.0})
    found = diagnosis(rows)
    figure = plot(overall, figure) if figure is not None else None
    uncalibrated = any(r["calibration"] == "none" for r in rows)
    coverages = sorted({r["calibration"][len("LOSO "):] for r in rows if r["calibration"].startswith("LOSO ")})
    durations = sorted({f"{float(d):g}" for d in durations})
    tables = [("Closed loop on the recorded test-scene windows",
               provenance + f"{len(windows)} windows ({', '.join(windows)}), {' / '.join(durations)} s each; "
               "predictors calibrated leaving the window's scene out (LOSO"
               + (": " + " or ".join(f"`{c}`" for c in coverages) + " margins, the calibration file's `coverage`"
                  if coverages else "") + ")"
               + (" or uncalibrated (none: the windows' own settings)" if uncalibrated else "") + ". "
               + ("The lead-in column: people who appear in the recording after t0 - 1 s walk into view for that "
                  "many seconds first, at their first velocity (0: as recorded). " if leads else "")
               + "Rates with 95 % Wilson intervals, means with 95 % Student t intervals; time to goal over the "
               "successful episodes.\n\n" + markdown_table(overall, by, METRICS, headers={"lead_in": "lead-in (s)"})
               + (f"\n\n![success and collision rates](figures/{figure.name})" if figure else "")),
              ("Targets (issue 12)", "The last column counts a collision only when the colliding person had been in "
               f"view (present and within the sensing range) for at least {UNSEEN:g} s: people who appear next to "
               "the robot, where the recording starts to annotate them, cannot be avoided by any planner."
               "\n\n" + targets_table(overall, found["unseen"] if found["statuses"] else None)),
              ("How the episodes ended", end_reasons_table(rows)),
              ("Per test scene", markdown_table(per_scene, ["scene"] + by, ("success", "collision",
                                                                            "collision_moving"), ci=False,
                                                headers={"lead_in": "lead-in (s)"}))]
    lead = lead_in_table(rows, found["unseen_ids"]) if found["statuses"] else ""
    if lead:
        tables.insert(2, ("With and without the lead-in", "The same windows and configurations run as recorded "
                          "and with a lead-in, as *without / with*: the collisions with a person in view for less "
                          f"than {UNSEEN:g} s are those with people who appeared next to the robot.\n\n" + lead))
    if found["statuses"]:
        tables += [("Why the targets are missed", found["why"]),
                   ("Plan statuses over all replans", "A verified plan is `ok` or `fallback`; `evasive`, "
                    "`braking` and `infeasible` mean no plan was verified against the predicted sets (sets that "
                    "block the way); `escape` is the exit plan of a robot that already overlapped a person's "
                    "set.\n\n" + found["statuses"]),
                   ("Every collision", "The replan before the first contact: its plan status, whether the person "
                    "was predicted (within the sensing range), whether the person's true position at contact "
                    "lay inside that prediction (a miss of the prediction) or not, and how long the person had "
                    "been in view at the contact.\n\n" + found["contacts"]),
                   ("Episodes that ran out of time", "Neither the goal nor a contact within the episode: how far "
                    "the robot still was from the goal at the end, its mean speed over the episode (95 % t "
                    "intervals), and in how many of them a person stood within 1 m of the goal at the end (a "
                    "goal among people who stand there).\n\n" + found["timeouts"])]
    used = {(r["predictor"], r["calibration"]) for r in rows if r["calibration"].startswith("LOSO")}
    tables.append(("The calibrations", "`safeplan calibrate --train loso:SCENE --predictor KIND --horizon 1.6 "
                   "--step 0.4` (alpha 0.05), one file per predictor and test scene (safeplan/sweeps/calibrations/, "
                   "`<kind>-<scene>.toml`, a kind's ':' written '-'; `--coverage pooled` files there, the default "
                   "`every_group` ones in calibrations/every_group/).\n\n" + calibration_table(used)))
    return tables


def _write_section(args, tables) -> int:
    """--add-section with --write-docs: the rows as the page's labelled section (see `_page_sections`)."""
    from datetime import UTC, datetime

    from _common import command_line
    page = Path(args.write_docs) / "recorded_closed_loop.md"
    if not page.is_file():
        print(f"{page}: no page to add the section to (write the page first)", file=sys.stderr)
        return 2
    date = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    text = page.read_text()
    start, end = SECTION_START.format(args.add_section), SECTION_END.format(args.add_section)
    rest = text[:text.index(start)] + text[text.index(end):] if start in text and end in text else text
    overall_table = "\n".join(line for line in tables[0][1].splitlines() if line.startswith("|"))
    merged = beside_page_rows(rest, tables[0][0], overall_table)
    if merged:
        tables.insert(1, ("Beside the configurations above", "The first table of this page with these "
                          "rows added in their place (the other rows as written above).\n\n" + merged))
    page.write_text(insert_section(text, args.add_section, section_text(args.add_section, tables,
                                                                        command_line(), date)))
    print(f"wrote {page} (section {args.add_section})", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    import argparse
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--from", dest="source", nargs="+", metavar="DIR",
                     help="finished sweep folder(s) of the sweep (several: their rows are pooled)")
    src.add_argument("--run", help="run (or resume) the sweep into this folder, episodes saved, then tabulate")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--sweep", nargs="+", default=[SWEEP],
                   help=f"the sweep(s) the folders ran, the first the main one (default {SWEEP})")
    p.add_argument("--before", nargs="+", default=(), metavar="DIR",
                   help="folder(s) of the same sweep run by the code before, for the comparison")
    p.add_argument("--before-label", default="the code before this page's changes (commit fb291ef)",
                   help="what --before ran")
    p.add_argument("--free-space", action="store_true",
                   help="also time every window's robot without people with both planners (about 1 s each)")
    p.add_argument("--add-section", choices=sorted(SECTIONS), default=None,
                   help="with --write-docs: write these rows as the page's labelled section of that name "
                        "(replacing it, or added before 'What is measured') and keep the rest of the page")
    add_docs_option(p)
    args = p.parse_args(argv)
    folders = [Path(d) for d in (args.source or [args.run])]
    from safeplan.sweep import find_sweep, load_sweep, run_sweep
    if args.run:
        run_sweep(load_sweep(find_sweep(args.sweep[0])), folders[0], workers=args.workers, resume=True,
                  save_episodes=True)
    rows = read_rows(folders)
    if not rows:
        print(f"{', '.join(map(str, folders))}: no results", file=sys.stderr)
        return 2
    sweeps = [load_sweep(find_sweep(name)) for name in args.sweep]
    have = {r["episode_id"] for r in rows}
    parts, known = [], set()
    for name, sweep in zip(args.sweep, sweeps):
        ids = {e.episode_id for e in sweep.episodes}
        known |= ids
        parts.append(f"{len(have & ids)} of the {len(ids)} episodes of `safeplan sweep {name}`")
    provenance = (", ".join(parts)
                  + (f" (pooled from {len(folders)} sweep folders; the episode ids are the sweeps')"
                     if len(folders) > 1 else "")
                  + (f"; {len(have - known)} rows of other sweeps" if have - known else "")
                  + ". ")
    figure = None
    if args.write_docs:
        figure = FIGURE if args.add_section is None else \
            Path(args.write_docs) / "figures" / f"{FIGURE.stem}_{args.add_section}.png"
    durations = {float(e.job(sweep.scenarios)["data"]["run"]["duration"]) for sweep in sweeps
                 for e in sweep.episodes if e.episode_id in have}
    tables = result_tables(rows, provenance, figure, durations or (12.0,))
    if args.add_section is not None:
        for title, text in tables:
            print(f"## {title}\n\n{text}\n")
        code = _write_section(args, tables) if args.write_docs else 0
        json.dump({"windows": sorted({r["scenario"] for r in rows}), "episodes": len(rows)}, sys.stderr)
        return code
    by = ["predictor", "calibration", "horizon", "planner", "lead_in"]
    before_rows = read_rows(args.before) if args.before else []
    if before_rows:
        common = {r["episode_id"] for r in before_rows} & have
        now_groups = sorted(summarize([r for r in rows if r["episode_id"] in common], by, METRICS[:3]), key=order)
        was_groups = summarize([r for r in before_rows if r["episode_id"] in common], by, METRICS[:3])
        table = before_after_table(now_groups, was_groups)
        if table:
            tables.insert(2, ("Before and after", f"The {len(common)} episodes run both ways, as *before / now*: "
                              f"*before* is this sweep run by {args.before_label}, *now* the rows above (the same "
                              "episodes: same windows, configurations and ids).\n\n" + table))
    tables.insert(3 if before_rows else 2, (
        "The 6 windows of the earlier page", "The first table of this page as written on 2026-12-15 03:29 UTC "
        "(`safeplan sweep recorded_exit` and `recorded_exit_band`: the #0 window of each recording, the first of "
        "the windows above), by the code of then (commit fb291ef; its LOSO rows are the pooled calibrations, the "
        "only ones then): the uncalibrated BA-FRS there is the reference the calibrated predictors are compared "
        "with.\n\n" + TODAY.rstrip("\n")))
    if args.free_space:
        windows = sorted({r["scenario"] for r in rows})
        tables.insert(len(tables) - 1, ("The time limit", "Every window's robot alone (its people removed), with "
                                        "both planners and the episodes' settings: a planner that needs most of "
                                        "the episode in free space could not pass with people in the way.\n\n"
                                        + free_space_table(args.sweep[0], windows)))
    for title, text, *_ in tables:
        print(f"## {title}\n\n{text}\n")
    write_docs(args, "recorded_closed_loop", [(t, x, {}) for t, x in tables])
    json.dump({"windows": sorted({r["scenario"] for r in rows}), "episodes": len(rows)}, sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
