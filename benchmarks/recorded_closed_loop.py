"""The closed loop on recorded pedestrians with calibrated predictions (ETH/UCY test scenes, leave one scene out).

The sweep `recorded_calibrated` (safeplan/sweeps/recorded_calibrated.toml) runs windows of the five test scenes
(biwi_eth, biwi_hotel, univ = students001 + students003, crowds_zara01, crowds_zara02). Each window is run with
every predictor calibrated on the other scenes (`safeplan calibrate --train loso:SCENE --predictor KIND --horizon
1.6`, files in safeplan/sweeps/calibrations/), so the window's people were never seen by its calibration, and with
the uncalibrated predictors of the windows' own settings (model around the last observed heading, sigma 0.3 rad,
90th-percentile speed, predictions 1.5 s ahead); each with the NLP and the spline planner.

The tables: per predictor x calibration x planner, success (goal reached without contact), collisions of any kind
and with the robot moving (> 0.05 m/s at the first contact), minimum distance, time to goal (successful episodes)
and coverage of the true positions, with 95 % Wilson intervals for rates and Student t intervals for means
(`safeplan.summary`); the issue-12 targets (no collision while moving, collisions in at most 10 % of windows,
success at least 70 %) checked per row; per scene; and, from the saved episodes, why targets are missed: the plan
statuses over all replans (a verified plan, or evasive / braking / infeasible when none was found), and for every
collision the robot's speed at contact, the plan status of the replan before it, and whether the colliding person
was predicted then and the contact point was inside that prediction.

    safeplan sweep recorded_calibrated --out out/recorded-calibrated --workers 2 --save-episodes
    python benchmarks/recorded_closed_loop.py --from out/recorded-calibrated --write-docs

`--run DIR` runs (or resumes) the sweep into DIR first, with episodes saved. `--sweep NAME` tabulates another
sweep of the same windows (e.g. `recorded_exit`, the configurations that matter with the exit mode); the page
then also compares it with `BEFORE` (this page's rows before the exit mode) and, with `--before DIR...`, with
the same sweep run by the code before the exit mode:

    safeplan sweep sweeps/recorded_exit.toml --out out/recorded-exit --workers 1 --save-episodes
    python benchmarks/recorded_closed_loop.py --sweep recorded_exit --from out/recorded-exit \
        --before out/recorded-before --write-docs

`--add-section NAME` writes the rows of the folders as a labelled section of the existing page (replacing that
section, or added before "What is measured"), keeps the rest of the page as it is, and lists those rows in the
page's first table beside its own: configurations run later than the page's folders, e.g. the 12 bafrs:band
episodes of recorded_exit beside its 12 bafrs episodes run again (the sweep recorded_exit_band holds these 24
alone, with the same episode ids):

    safeplan sweep sweeps/recorded_exit_band.toml --out out/recorded-exit-band --workers 1 --save-episodes
    python benchmarks/recorded_closed_loop.py --sweep recorded_exit --from out/recorded-exit-band \
        --add-section band --write-docs
"""
from __future__ import annotations

import json
import os
import sys
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import REPO, add_docs_option, write_docs  # noqa: E402

from safeplan.summary import read_results  # noqa: E402
from safeplan.summary.stats import MOVING, mean_ci, summarize, wilson_ci  # noqa: E402
from safeplan.summary.tables import _cell, markdown_table  # noqa: E402

SWEEP = "recorded_calibrated"
CAL_COLUMN = "predictor.calibration"
METRICS = ("success", "collision", "collision_moving", "min_distance", "time_to_goal", "path_length", "coverage")
VERIFIED = ("ok", "fallback")
TEST_SCENE = {"biwi_eth": "biwi_eth", "biwi_hotel": "biwi_hotel", "students001": "univ", "students003": "univ",
              "crowds_zara01": "crowds_zara01", "crowds_zara02": "crowds_zara02"}
FIGURE = REPO / "docs" / "results" / "figures" / "recorded_closed_loop.png"
# The same windows and configurations before the exit mode (a robot overlapping a person's set braked where it
# stood, status infeasible): `recorded_calibrated`, 6 windows, this page as written on 2026-12-15 01:19 UTC.
# (predictor, calibration, horizon, planner): (n, success, collision, collision while moving) in episodes.
BEFORE = {("cv", "LOSO", "1.6", "nlp"): (6, 3, 2, 1), ("cv", "LOSO", "1.6", "spline"): (6, 3, 0, 0),
          ("cv", "LOSO", "3.2", "nlp"): (6, 4, 1, 1), ("cv", "LOSO", "3.2", "spline"): (6, 3, 1, 0),
          ("frs", "LOSO", "1.6", "nlp"): (6, 1, 1, 1), ("frs", "LOSO", "1.6", "spline"): (6, 0, 2, 2),
          ("bafrs", "LOSO", "1.6", "nlp"): (6, 1, 2, 2), ("bafrs", "LOSO", "1.6", "spline"): (6, 0, 2, 2),
          ("frs", "none", "1.5", "nlp"): (6, 0, 0, 0), ("frs", "none", "1.5", "spline"): (6, 0, 1, 0),
          ("bafrs", "none", "1.5", "nlp"): (6, 5, 0, 0), ("bafrs", "none", "1.5", "spline"): (6, 0, 0, 0),
          ("bafrs", "none", "3", "nlp"): (6, 2, 2, 1), ("bafrs", "none", "3", "spline"): (6, 0, 1, 0)}


def with_method(rows) -> list:
    """Rows with 'calibration' ('LOSO' or 'none'), 'horizon' (the prediction horizon, s) and 'scene' (the test
    scene of the window) added; a calibrated row's 'predictor' is its calibration's kind (the file's name
    `<kind>-<scene>.toml`; the sweep's table gives the scenario's kind there)."""
    out = []
    for r in rows:
        scene = TEST_SCENE.get(str(r["scenario"]).split("#")[0], str(r["scenario"]).split("#")[0])
        cal = r.get(CAL_COLUMN)
        if cal:
            kind = calibration_kind(cal)
            horizon = 3.2 if "h3.2" in Path(cal).parts else 1.6
            out.append(dict(r, predictor=kind, calibration="LOSO", horizon=horizon, scene=scene))
        else:
            out.append(dict(r, calibration="none", horizon=float(r.get("predictor.horizon") or 1.5), scene=scene))
    return out


def calibration_kind(path) -> str:
    """The predictor kind of a calibration file named `<kind>-<test scene>.toml`, where a kind's ':' is written
    '-' (calibrations/bafrs-band-univ.toml: 'bafrs:band'; test scenes have no '-')."""
    return Path(path).stem.rsplit("-", 1)[0].replace("-", ":")


def key_of(r) -> tuple:
    return (r["predictor"], r["calibration"], f"{r['horizon']:g}", r["planner"])


def order(g) -> tuple:
    kinds = ["cv", "frs", "bafrs", "bafrs:band", "bayes"]
    return (g.get("calibration") != "LOSO", kinds.index(g["predictor"]) if g["predictor"] in kinds else 9,
            float(g.get("horizon") or 0), g.get("planner"), g.get("scene", ""))


def order_key(k: tuple) -> tuple:
    return order({"predictor": k[0], "calibration": k[1], "horizon": k[2], "planner": k[3]})


def targets_table(groups) -> str:
    """Whether each group meets the issue's targets: no collision while moving, collisions <= 10 %, success >= 70 %."""
    lines = ["| predictor | calibration | horizon (s) | planner | n | no collision while moving | "
             "collisions <= 10 % | success >= 70 % |", "|---|---|---|---|---|---|---|---|"]
    for g in groups:
        def mark(ok, stat):
            return ("yes" if ok else "**no**") + f" ({_cell(stat, 'success', ci=False)})"
        lines.append(f"| {g['predictor']} | {g['calibration']} | {g['horizon']:g} | {g['planner']} | {g['episodes']} | "
                     f"{mark(g['collision_moving']['mean'] == 0, g['collision_moving'])} | "
                     f"{mark(g['collision']['mean'] <= 0.10, g['collision'])} | "
                     f"{mark(g['success']['mean'] >= 0.70, g['success'])} |")
    return "\n".join(lines)


def _counts(g) -> tuple:
    n = g["episodes"]
    return (n,) + tuple(round(g[m]["mean"] * n) for m in ("success", "collision", "collision_moving"))


def before_after_table(groups, before_groups=()) -> str:
    """Per group: episodes of success, collisions and collisions while moving, as `BEFORE` (this page before the
    exit mode), in `before_groups` (the same sweep by the code before the exit mode; '-' without) and now."""
    before = {key_of(dict(g, horizon=float(g["horizon"]))): _counts(g) for g in before_groups}
    lines = ["| predictor | calibration | horizon (s) | planner | n (page / before / now) | success | collisions "
             "| collisions while moving |", "|---|---|---|---|---|---|---|---|"]
    for g in groups:
        key = (g["predictor"], g["calibration"], f"{g['horizon']:g}", g["planner"])
        page, ran, now = BEFORE.get(key), before.get(key), _counts(g)
        if page is None and ran is None:
            continue
        cols = [" / ".join("-" if src is None else str(src[j]) for src in (page, ran, now)) for j in range(4)]
        lines.append("| " + " | ".join(key) + " | " + " | ".join(cols) + " |")
    if before:  # the configurations run both ways, summed
        keys = [(g["predictor"], g["calibration"], f"{g['horizon']:g}", g["planner"]) for g in groups]
        both = [(before[k], _counts(g)) for k, g in zip(keys, groups) if k in before]
        tot = [" / ".join(["-"] + [str(sum(pair[side][j] for pair in both)) for side in (0, 1)]) for j in range(4)]
        lines.append("| **all run both ways** | | | | " + " | ".join(tot) + " |")
    shown = {(g["predictor"], g["calibration"], f"{g['horizon']:g}", g["planner"]) for g in groups}
    for key in sorted(set(BEFORE) - shown, key=order_key):  # the page's other rows, not run again
        cols = [f"{BEFORE[key][j]} / - / -" for j in range(4)]
        lines.append("| " + " | ".join(key) + " | " + " | ".join(cols) + " |")
    return "\n".join(lines) if len(lines) > 2 else ""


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
    lines = ["| predictor | calibration | horizon (s) | planner | " + " | ".join(kinds) + " |",
             "|---|---|---|---|" + "---|" * len(kinds)]
    for key in sorted(groups, key=order_key):
        lines.append("| " + " | ".join(key) + " | " + " | ".join(str(groups[key].get(k, 0)) for k in kinds) + " |")
    return "\n".join(lines)


def _interp(times, positions, t) -> np.ndarray:
    return np.array([np.interp(t, times, positions[:, 0]), np.interp(t, times, positions[:, 1])])


def episode_diagnosis(path: Path) -> dict:
    """From one saved episode: counts of plan statuses over its replans, and for its first contact (if any) the
    person, time, plan status of the replan before, whether that person was predicted then, whether the robot
    disk already overlapped that prediction at the replan (the set grown by the person's radius, as the planner
    got it), and whether the person's true position at contact lay inside that prediction (None when not
    predicted)."""
    from safeplan import Episode
    from safeplan.metrics import compute_metrics
    ep = Episode.load(path)
    statuses = Counter(str(s.plan.get("status", "")) for s in ep.steps)
    per = compute_metrics(ep)["per_human"]
    hits = [(v["first_collision_time"], name) for name, v in per.items() if v.get("first_collision_time") is not None]
    goal = np.asarray(ep.scenario.robot.goal, dtype=float)[:2]
    out = {"statuses": statuses, "contact": None,
           "goal_left": float(np.hypot(*(np.asarray(ep.states[-1][:2], dtype=float) - goal))),
           "mean_speed": float(np.mean(np.asarray(ep.states)[:, 3])) if np.asarray(ep.states).shape[1] > 3 else None}
    if hits:
        t_hit, name = min(hits)
        i = ep.human_names.index(name)
        before = [s for s in ep.steps if s.t <= t_hit]
        step = before[-1] if before else None
        hs = step.humans[i] if step is not None else None
        occ = hs.occupancy if hs is not None else None
        inside = overlapped = None
        if occ is not None:
            import shapely
            from safeplan.plan import set_at
            robot_at = shapely.points(_interp(np.asarray(ep.times), np.asarray(ep.states)[:, :2], step.t))
            reach_of = float(ep.scenario.robot.radius) + float(ep.scenario.humans[i].radius)
            overlapped = bool(shapely.distance(set_at(occ, step.t), robot_at) < reach_of)
        if occ is not None and occ.covers(t_hit):
            p = _interp(ep.human_times, ep.human_positions[i], t_hit)
            inside = bool(occ.contains(p[None, :], t_hit)[0])
        out["contact"] = {"person": name, "t": float(t_hit), "status": None if step is None else
                          str(step.plan.get("status", "")), "predicted": occ is not None, "inside": inside,
                          "overlapped": overlapped, "replan_t": None if step is None else float(step.t),
                          "replan_speed": None if step is None else float(step.robot_state[3])}
    return out


def diagnosis(rows) -> tuple:
    """(plan-status table, contact table, timeout table) from each row's saved episode
    (FOLDER/episodes/<id>.npz); empty strings without saved episodes."""
    status_by: dict = {}
    left: dict = {}
    contacts = []
    for r in rows:
        f = Path(r["_folder"]) / "episodes" / f"{r['episode_id']}.npz"
        if r.get("status") != "ok" or not f.is_file():
            continue
        d = episode_diagnosis(f)
        key = key_of(r)
        status_by.setdefault(key, Counter()).update(d["statuses"])
        left.setdefault(key, []).append((bool(r.get("success")), bool(r.get("collision")), d["goal_left"],
                                         d["mean_speed"]))
        if d["contact"] is not None:
            contacts.append((r, d["contact"]))
    kinds = sorted({k for c in status_by.values() for k in c}, key=lambda k: (k not in VERIFIED, k))
    lines = ["| predictor | calibration | horizon (s) | planner | replans | verified plan | " + " | ".join(kinds)
             + " |", "|---|---|---|---|---|---|" + "---|" * len(kinds)]
    for key in sorted(status_by, key=order_key):
        c = status_by[key]
        n = sum(c.values())
        ver = wilson_ci(sum(c[k] for k in VERIFIED), n)
        lines.append("| " + " | ".join(key) + f" | {n} | {_cell(ver, 'success', ci=False)} | "
                     + " | ".join(f"{100 * c.get(k, 0) / n:.0f} %" for k in kinds) + " |")
    clines = ["| window | predictor | calibration | horizon (s) | planner | t (s) | robot speed (m/s) | plan before "
              "(replan at, s) | robot speed at the replan (m/s) | person predicted | robot inside its set at the "
              "replan | contact point inside the prediction |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r, c in sorted(contacts, key=lambda rc: order(rc[0]) + (rc[0]["scenario"],)):
        clines.append(f"| {r['scenario']} | " + " | ".join(key_of(r)) + f" | {c['t']:.1f} | "
                      f"{(r.get('contact_speed') or 0.0):.2f} | {c['status']} ({c['replan_t']:.1f}) | "
                      f"{c['replan_speed']:.2f} | "
                      f"{'yes' if c['predicted'] else 'no'} | {yes_no(c['overlapped'])} | {yes_no(c['inside'])} |")
    tlines = ["| predictor | calibration | horizon (s) | planner | timeouts | distance left to the goal (m) | "
              "mean robot speed (m/s) |", "|---|---|---|---|---|---|---|"]
    for key in sorted(left, key=order_key):
        t = [x for x in left[key] if not x[0] and not x[1]]
        if t:
            tlines.append("| " + " | ".join(key) + f" | {len(t)} | "
                          f"{_cell(mean_ci([x[2] for x in t], bounds=(0, np.inf)), 'goal_left')} | "
                          f"{_cell(mean_ci([x[3] for x in t], bounds=(0, np.inf)), 'speed')} |")
    if not status_by:
        return "", "", "", ""
    return "\n".join(lines), "\n".join(clines), "\n".join(tlines), why_text(contacts, left)


def yes_no(value) -> str:
    return "-" if value is None else ("yes" if value else "no")


def why_text(contacts, left) -> str:
    """Counts behind the missed targets, over every saved episode: how the collisions came about and how far the
    timed-out episodes got."""
    n = len(contacts)
    if n == 0:
        return "No collision in any saved episode."
    moving = sum((r.get("contact_speed") or 0.0) > MOVING for r, _ in contacts)
    status = Counter(c["status"] for _, c in contacts)
    predicted = sum(c["predicted"] for _, c in contacts)
    inside = sum(bool(c["inside"]) for _, c in contacts)
    overlapped = sum(bool(c["overlapped"]) for _, c in contacts)
    moving_status = Counter(c["status"] for r, c in contacts if (r.get("contact_speed") or 0.0) > MOVING)
    timeouts = {k: [x for x in v if not x[0] and not x[1]] for k, v in left.items()}
    n_t = sum(len(v) for v in timeouts.values())
    spline_t = sum(len(v) for k, v in timeouts.items() if k[3] == "spline")
    per_planner = Counter(k[3] for k, v in left.items() for _ in v)
    lines = [f"- {n} collisions in {sum(len(v) for v in left.values())} episodes; {moving} of them with the robot "
             f"moving (> {MOVING} m/s), {n - moving} with a person walking into a robot that had stopped.",
             "- The plan of the replan before the contact: " + ", ".join(f"{k} {v}" for k, v in status.most_common())
             + (" (with the robot moving: " + ", ".join(f"{k} {v}" for k, v in moving_status.most_common()) + ")"
                if moving_status else "")
             + f". The robot disk already overlapped the colliding person's predicted set at that replan in "
             f"{overlapped} of {n}: then no plan can be verified, and the planner returns the exit plan (`escape`, "
             "the motion out of the sets soonest that does not drive toward the person in the next 0.5 s) or the "
             "braking plan (`infeasible`) when braking ranks first.",
             f"- The colliding person was predicted at that replan in {predicted} of {n} collisions, and the contact "
             f"point lay inside that prediction in {inside} of {n}. A contact inside the prediction is not a miss of "
             "the prediction: the robot was caught by a predicted set it could not leave in time (the recorded "
             "people walk up to 1.5 m/s, the robot drives at most 1 m/s, and the people replay their tracks "
             "without reacting to it).",
             "- Collisions per window: " + ", ".join(f"{w} {k}" for w, k in Counter(r["scenario"] for r, _ in
                                                                                 contacts).most_common()) + ".",
             f"- {n_t} episodes ran out of time without contact, {spline_t} of them with the spline planner "
             f"({per_planner.get('spline', 0)} spline episodes in all).",
             ]
    return "\n".join(lines)


def calibration_table(kinds=None) -> str:
    """The calibration files of the sweep (those of the predictor kinds `kinds`, default all): fitted speed, sigma,
    P(rational), margins at 0.8 s, 1.6 s and the last look-ahead, number of calibration samples."""
    import reach
    folder = REPO / "safeplan" / "sweeps" / "calibrations"
    cals = []
    for f in folder.rglob("*.toml"):
        kind, scene = calibration_kind(f), f.stem.rsplit("-", 1)[1]
        if kinds is not None and kind not in kinds:
            continue
        cal = reach.Calibration.load(f)
        cals.append((order({"predictor": kind, "calibration": "LOSO", "horizon": cal.horizon, "planner": ""})
                     + (scene,), kind, scene, cal))
    lines = ["| predictor | horizon (s) | test scene | speed (m/s) | sigma (rad) | P(rational) | margin at 0.8 s (m) | "
             "margin at 1.6 s (m) | margin at the horizon (m) | samples |", "|---|---|---|---|---|---|---|---|---|---|"]
    for _, kind, scene, cal in sorted(cals, key=lambda c: c[0]):
        m = dict(zip([round(float(t), 2) for t in cal.lookaheads], cal.margins))
        lines.append(f"| {kind} | {cal.horizon:g} | {scene} | {cal.speed:.2f} | {cal.sigma:.3f} | {cal.prior[0]:.3f} | "
                     f"{m.get(0.8, float('nan')):.2f} | {m.get(1.6, float('nan')):.2f} | {cal.margins[-1]:.2f} | "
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
    labels = [f"{g['predictor']} {'cal' if g['calibration'] == 'LOSO' else 'uncal'} {g['horizon']:g}s\n{g['planner']}"
              for g in groups]
    x = np.arange(len(groups))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    for ax, metric, target in zip(axes, ("success", "collision", "collision_moving"), (0.7, 0.1, 0.0)):
        m = np.array([g[metric]["mean"] for g in groups])
        lo = np.array([g[metric]["lo"] for g in groups])
        hi = np.array([g[metric]["hi"] for g in groups])
        colors = ["tab:blue" if g["calibration"] == "LOSO" else "tab:gray" for g in groups]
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


def _raw_ids(folder: Path) -> list:
    """{id as `read_results` types it: id as written (16 hex digits)} for FOLDER/results.csv."""
    import csv
    out = {}
    with open(Path(folder) / "results.csv", newline="") as f:
        for row in csv.DictReader(f):
            raw = row["episode_id"]
            out[raw] = raw
            if raw.isdigit():
                out[int(raw)] = raw
    return out


#: the labelled sections `--add-section` writes into the page beside its rows: name -> (heading, what it holds)
SECTIONS = {"band": ("The speed-band BA-FRS (bafrs:band), run separately",
                     ("The LOSO-calibrated speed-band BA-FRS (`bafrs:band`, 1.6 s ahead; [the speed band]"
                      "(../guide/real_people.md#a-speed-band-that-follows-the-person-bafrsband)) on the same windows "
                      "(`safeplan sweep recorded_exit_band`: its episodes of `recorded_exit`), run later than the "
                      "rows above and tabulated by the same code path. The sweep folders of the rows above are not "
                      "kept, so the page keeps those rows as written and adds these here. The single-speed BA-FRS "
                      "calibrated the same way (`bafrs`, LOSO) runs again beside the band, by the same code in the "
                      "same run: the difference between its rows here and its rows above is what the code changed "
                      "in between, and the band is compared with the rows of this section."))}
SECTION_START, SECTION_END = "<!-- section {}: start -->", "<!-- section {}: end -->"


def read_rows(folders) -> list:
    """The rows of the sweep folders, pooled (an episode id once), with `with_method`'s columns and '_folder'."""
    rows, seen = [], set()
    for folder in folders:
        ids = _raw_ids(folder)                 # read_results types an all-digit id as a number
        for r in read_results(folder):
            eid = ids.get(r["episode_id"], str(r["episode_id"]))
            if eid not in seen:
                seen.add(eid)
                rows.append(dict(r, episode_id=eid, _folder=str(folder)))
    return with_method(rows)


def result_tables(rows, provenance: str, figure: Path | None) -> list:
    """The page's (title, Markdown) tables from the rows: overall (with the figure, if given), targets, how the
    episodes ended, per scene, and from saved episodes why targets are missed, plan statuses, every collision and
    the timeouts; then the calibration files of the rows' calibrated kinds."""
    by = ["predictor", "calibration", "horizon", "planner"]
    overall = sorted(summarize(rows, by, METRICS), key=order)
    per_scene = sorted(summarize(rows, ["scene"] + by, ("success", "collision", "collision_moving")),
                       key=lambda g: (g["scene"],) + order(g))
    windows = sorted({r["scenario"] for r in rows})
    status_table, contact_table, timeout_table, why = diagnosis(rows)
    figure = plot(overall, figure) if figure is not None else None
    uncalibrated = any(r["calibration"] == "none" for r in rows)
    tables = [("Closed loop on the recorded test-scene windows",
               provenance + f"{len(windows)} windows ({', '.join(windows)}), 12 s each; predictors calibrated leaving the "
               "window's scene out (LOSO)" + (" or uncalibrated (none)" if uncalibrated else "") + ". Rates with 95 % "
               "Wilson intervals, means with 95 % Student t intervals; time to goal over the successful episodes. "
               + ("The uncalibrated rows are the windows' own settings with today's code; " if uncalibrated else "")
               + "the earlier 16-window results are on the [comparison sweep page]"
               "(sweep.md#recorded-pedestrians-ethucy).\n\n"
               + markdown_table(overall, by, METRICS)
               + (f"\n\n![success and collision rates](figures/{figure.name})" if figure else "")),
              ("Targets (issue 12)", targets_table(overall)),
              ("How the episodes ended", end_reasons_table(rows)),
              ("Per test scene", markdown_table(per_scene, ["scene"] + by, ("success", "collision",
                                                                            "collision_moving"), ci=False))]
    if status_table:
        tables += [("Why the targets are missed", why), ("Plan statuses over all replans", "A verified plan is `ok` or `fallback`; `evasive`, "
                    "`braking` and `infeasible` mean no plan was verified against the predicted sets (sets that "
                    "block the way); `escape` is the exit plan of a robot that already overlapped a person's "
                    "set.\n\n" + status_table),
                   ("Every collision", "The replan before the first contact: its plan status, whether the person "
                    "was predicted (within the sensing range), and whether the person's true position at contact "
                    "lay inside that prediction (a miss of the prediction) or not.\n\n" + contact_table),
                   ("Episodes that ran out of time", "Neither the goal nor a contact within the episode: how far "
                    "the robot still was from the goal at the end, and its mean speed over the episode (95 % t "
                    "intervals).\n\n" + timeout_table)]
    kinds = {r["predictor"] for r in rows if r["calibration"] == "LOSO"}
    tables.append(("The calibrations", "`safeplan calibrate --train loso:SCENE --predictor KIND --horizon H "
                   "--step 0.4` (alpha 0.05; H = 1.6 s, or 3.2 s in calibrations/h3.2/), one file per predictor and "
                   "test scene (safeplan/sweeps/calibrations/, `<kind>-<scene>.toml`, a kind's ':' written '-').\n\n"
                   + calibration_table(kinds)))
    return tables


def section_text(name: str, tables: list, command: str, date: str) -> str:
    """The Markdown of a labelled section: its heading (##), what it holds, the command and date, and every table
    as a ### subsection, between the markers SECTION_START / SECTION_END with the name."""
    heading, about = SECTIONS[name]
    lines = [SECTION_START.format(name), f"## {heading}", "", about, "", f"Command: `{command}` ({date}).", ""]
    for title, text in tables:
        lines += [f"### {title}", "", text, ""]
    return "\n".join(lines + [SECTION_END.format(name)]) + "\n"


def page_table(page: str, title: str) -> list:
    """The lines of the first Markdown table under the heading `## title` of a page (header, rule, rows); [] when
    the page has no such heading or table."""
    lines = page.splitlines()
    try:
        i = lines.index(f"## {title}")
    except ValueError:
        return []
    table = []
    for line in lines[i + 1:]:
        if line.startswith("## "):
            break
        if line.startswith("|"):
            table.append(line)
        elif table:
            break
    return table


def beside_page_rows(page: str, title: str, table: str, mark: str = ", this section") -> str:
    """The rows of `table` (Markdown, header + rule + rows) merged into the page's table under `## title` with the
    same header, each row in `order_key` order of its first four cells (predictor, calibration, horizon, planner),
    the calibration cell of each added row followed by `mark` (a configuration both in the page and in `table`
    keeps both rows, the page's first); '' when the page has no table with that header."""
    old, new = page_table(page, title), table.splitlines()
    if len(old) < 2 or len(new) < 2 or old[0] != new[0]:
        return ""
    cells = [c.strip() for c in old[0].strip("|").split("|")]
    if cells[:4] != ["predictor", "calibration", "horizon", "planner"]:
        return ""

    def key(line):
        return order_key(tuple(c.strip() for c in line.strip("|").split("|")[:4]))

    def marked(line):
        cells = line.split("|")
        cells[2] = f" {cells[2].strip()}{mark} "
        return "|".join(cells)
    rows = [(key(line), 0, line) for line in old[2:]] + [(key(line), 1, marked(line)) for line in new[2:]]
    return "\n".join(old[:2] + [line for _, _, line in sorted(rows, key=lambda r: r[:2])])


def insert_section(page: str, name: str, section: str) -> str:
    """The page with the section `name` replaced by `section`, or, the first time, inserted before the page's
    closing '## What is measured' (at the end without one). The rest of the page is kept as it is."""
    start, end = SECTION_START.format(name), SECTION_END.format(name)
    if start in page and end in page:
        a, b = page.index(start), page.index(end) + len(end)
        return page[:a] + section.rstrip("\n") + page[b:]
    marker = "\n## What is measured\n"
    if marker in page:
        a = page.index(marker) + 1
        return page[:a] + section + "\n" + page[a:]
    return page.rstrip("\n") + "\n\n" + section


def main(argv=None) -> int:
    import argparse
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--from", dest="source", nargs="+", metavar="DIR",
                     help="finished sweep folder(s) of recorded_calibrated (several: their rows are pooled)")
    src.add_argument("--run", help="run (or resume) the sweep into this folder, episodes saved, then tabulate")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--sweep", default=SWEEP, help=f"the sweep the folders ran (default {SWEEP})")
    p.add_argument("--before", nargs="+", default=(), metavar="DIR",
                   help="folder(s) of the same sweep run by the code before the exit mode, for the comparison")
    p.add_argument("--add-section", choices=sorted(SECTIONS), default=None,
                   help="with --write-docs: write these rows as the page's labelled section of that name "
                        "(replacing it, or added before 'What is measured') and keep the rest of the page")
    add_docs_option(p)
    args = p.parse_args(argv)
    folders = [Path(d) for d in (args.source or [args.run])]
    if args.run:
        from safeplan.sweep import find_sweep, load_sweep, run_sweep
        run_sweep(load_sweep(find_sweep(args.sweep)), folders[0], workers=args.workers, resume=True, save_episodes=True)
    rows = read_rows(folders)
    if not rows:
        print(f"{', '.join(map(str, folders))}: no results", file=sys.stderr)
        return 2
    from safeplan.sweep import find_sweep, load_sweep
    sweep_ids = {e.episode_id for e in load_sweep(find_sweep(args.sweep)).episodes}
    have = {r["episode_id"] for r in rows}
    provenance = (f"{len(have & sweep_ids)} of the {len(sweep_ids)} episodes of `safeplan sweep {args.sweep}`"
                  + (f" (pooled from {len(folders)} sweep folders run in parts; the episode ids are the sweep's)"
                     if len(folders) > 1 else "")
                  + (f"; {len(have - sweep_ids)} rows that are not episodes of the sweep" if have - sweep_ids else "")
                  + ". ")
    figure = None
    if args.write_docs:
        figure = FIGURE if args.add_section is None else \
            Path(args.write_docs) / "figures" / f"{FIGURE.stem}_{args.add_section}.png"
    tables = result_tables(rows, provenance, figure)
    if args.add_section is not None:
        for title, text in tables:
            print(f"## {title}\n\n{text}\n")
        if args.write_docs:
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
            section = section_text(args.add_section, tables, command_line(), date)
            page.write_text(insert_section(text, args.add_section, section))
            print(f"wrote {page} (section {args.add_section})", file=sys.stderr)
        json.dump({"windows": sorted({r["scenario"] for r in rows}), "episodes": len(rows)}, sys.stderr)
        return 0
    by = ["predictor", "calibration", "horizon", "planner"]
    overall = sorted(summarize(rows, by, METRICS), key=order)
    before_rows = []
    for folder in args.before:
        before_rows += [dict(r, _folder=str(folder)) for r in read_results(folder)]
    before_groups = summarize(with_method(before_rows), by, ("success", "collision", "collision_moving")) \
        if before_rows else []
    before = before_after_table(overall, before_groups) if args.sweep != SWEEP else ""
    if before:
        tables.insert(2, ("Before and after the exit mode", "Episodes of each configuration, as *page / before / "
                          "now*. Before the exit mode a robot that already overlapped a person's predicted set "
                          "braked where it stood (status `infeasible`); now it drives the exit plan (`escape`, "
                          "[the exit plan](../guide/planners.md#when-the-robot-is-already-inside-a-predicted-set-"
                          "the-exit-plan)) and the evasive plan prefers being at rest at an unavoidable contact. "
                          "*page*: the rows of this page as written on 2026-12-15 01:19 UTC (`safeplan sweep "
                          "recorded_calibrated`, the same windows, all 14 configurations; there the contact check "
                          "found a turning robot's contact a fraction of a millimetre early, and two episodes "
                          "stopped there did not score as collisions: cv LOSO 1.6 spline and frs none 1.5 nlp, one "
                          "short in that page's table of how the episodes ended); *before*: "
                          + (f"this sweep run by the code before the exit mode (commit f617001) with today's "
                             f"contact check ({len(before_rows)} episodes); " if before_rows else "not run; ")
                          + "*now*: the rows above.\n\n" + before))
    for title, text, *_ in tables:
        print(f"## {title}\n\n{text}\n")
    write_docs(args, "recorded_closed_loop", [(t, x, {}) for t, x in tables])
    json.dump({"windows": sorted({r["scenario"] for r in rows}), "episodes": len(rows)}, sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
