"""Sweep summaries: per-group means with 95 % confidence intervals, the comparison tables and the paper's plots.

Input: a sweep's OUT/results.csv (one row per episode, see `safeplan.sweep`). Rows are grouped by scenario,
predictor, planner and the sweep's axes (seed excluded); per group and metric:
- rates (success, collision, reached_goal, collision_moving: a collision while the robot moved faster than
  `MOVING`, i.e. not a person walking into a robot that had stopped): the share of episodes, with the
  **Wilson score interval** (95 %),
  which stays inside [0, 1] and is not degenerate at 0 % or 100 % (a t interval would be [1, 1] for 3 of 3);
- every other metric: the mean over the episodes where it is defined, with the **Student t interval** (95 %),
  mean +- t_{0.975, n-1} s / sqrt(n) (none for n = 1), cut to the metric's range (coverage in [0, 1], times,
  distances and areas non-negative); time_to_goal is averaged over the episodes that reached the goal only
  (its n says how many);
- coverage of the recorded people by look-ahead: the pooled share inside / predicted over all episodes, with a
  Wilson interval over the pooled pairs (the pairs of one episode are not independent, so read it as a
  lower bound of the uncertainty).

`write_summary(out)` writes OUT/summary.csv (every group and statistic), OUT/summary.md (the tables) and
OUT/figures/*.png (matplotlib, Agg): success and collision rates, time to goal, minimum distance and planning time
against δ and against the prior for every scenario swept over them, the rates per scenario, and the
recorded-pedestrian coverage and conservativeness. `python -m safeplan.summary OUT [--update DOC.md]` re-makes
them from the CSV and can replace the text between `<!-- sweep-tables:begin -->` and `<!-- sweep-tables:end -->`
in a Markdown file with the tables.
"""
from __future__ import annotations

import csv
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

from .errors import SafeplanError

#: Metrics that are 0/1 per episode (Wilson intervals).
RATES = ("success", "collision", "reached_goal", "collision_moving")
#: m/s: a contact at a lower robot speed is a person walking into a robot that has stopped.
MOVING = 0.05
#: The metrics summarised per group, in table order.
SUMMARY_METRICS = ("success", "collision", "collision_moving", "time_to_goal", "min_distance", "min_clearance",
                   "time_in_personal_space", "path_length", "planning_time_mean", "planning_time_max",
                   "prediction_time_mean", "coverage", "conservativeness")
#: What the plots against δ and prior show.
PLOT_METRICS = (("success", "success rate"), ("collision", "collision rate"), ("time_to_goal", "time to goal (s)"),
                ("min_distance", "minimum distance (m)"), ("planning_time_mean", "planning time per step (s)"))
#: The range each metric lives in; a t interval is cut to it (a share cannot exceed 1, a time cannot be negative).
BOUNDS = {"coverage": (0.0, 1.0), "min_clearance": (-math.inf, math.inf)}
DEFAULT_BOUNDS = (0.0, math.inf)
UNITS = {"time_to_goal": "s", "min_distance": "m", "min_clearance": "m", "time_in_personal_space": "s",
         "path_length": "m", "planning_time_mean": "s", "planning_time_max": "s", "prediction_time_mean": "s"}
BEGIN, END = "<!-- sweep-tables:begin -->", "<!-- sweep-tables:end -->"
NON_GROUP = {"episode_id", "seed", "status", "end_reason", "n_humans", "coverage_lookahead", "wall_time", "cpu_time",
             "worker", "error"}


# -- reading ---------------------------------------------------------------------------------------------------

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
    """The rows of a results CSV (or of OUT/results.csv for a folder), values typed (None for empty cells).

    Only complete rows are returned (`safeplan.sweep.row_problem`), each episode once (its first row); a row
    left out is reported with a warning naming its line."""
    import warnings

    from .sweep.results import RESULTS_FILE, line_fields, row_problem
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
        rows.append({k: _parse(v) for k, v in zip(header, fields)})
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


# -- statistics --------------------------------------------------------------------------------------------------

def t_quantile(p: float, dof: int) -> float:
    """The p-quantile of Student's t with `dof` degrees of freedom."""
    from scipy import stats
    return float(stats.t.ppf(p, dof))


def mean_ci(values, level: float = 0.95, bounds=(-math.inf, math.inf)) -> dict:
    """{'mean', 'lo', 'hi', 'n'} of the defined values: the mean with its Student t interval, cut to `bounds`
    (the metric's range); lo = hi = None for n < 2, everything None for n = 0."""
    v = [float(x) for x in values if x is not None and not (isinstance(x, float) and math.isnan(x))]
    n = len(v)
    if n == 0:
        return {"mean": None, "lo": None, "hi": None, "n": 0}
    m = sum(v) / n
    if n < 2 or any(math.isinf(x) for x in v):
        return {"mean": m, "lo": None, "hi": None, "n": n}
    s = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1))
    half = t_quantile(0.5 + level / 2, n - 1) * s / math.sqrt(n)
    return {"mean": m, "lo": max(bounds[0], m - half), "hi": min(bounds[1], m + half), "n": n}


def wilson_ci(k: int, n: int, level: float = 0.95) -> dict:
    """{'mean', 'lo', 'hi', 'n'}: the share k / n with its Wilson score interval (None for n = 0)."""
    if n == 0:
        return {"mean": None, "lo": None, "hi": None, "n": 0}
    from scipy import stats
    z = float(stats.norm.ppf(0.5 + level / 2))
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return {"mean": p, "lo": min(p, max(0.0, centre - half)), "hi": max(p, min(1.0, centre + half)), "n": n}


def summarize(rows, by, metrics=SUMMARY_METRICS, level: float = 0.95) -> list:
    """One dict per group of `rows` (grouped by the columns `by`, in first-seen order): the group's values,
    'episodes' (rows with status ok), 'errors', and per metric a dict {'mean', 'lo', 'hi', 'n'}."""
    groups: dict = {}
    for r in rows:
        key = tuple(json.dumps(r.get(c), sort_keys=True) for c in by)
        groups.setdefault(key, []).append(r)
    out = []
    for key, members in groups.items():
        ok = [r for r in members if r.get("status") == "ok"]
        g = {c: members[0].get(c) for c in by}
        g["episodes"] = len(ok)
        g["errors"] = len(members) - len(ok)
        for m in metrics:
            if m == "collision_moving":
                vals = [bool(r.get("collision")) and (r.get("contact_speed") or 0.0) > MOVING for r in ok
                        if r.get("collision") is not None]
                g[m] = wilson_ci(sum(vals), len(vals), level)
            elif m in RATES:
                vals = [bool(r.get(m)) for r in ok if r.get(m) is not None]
                g[m] = wilson_ci(sum(vals), len(vals), level)
            elif m == "time_to_goal":
                g[m] = mean_ci([r.get(m) for r in ok if r.get("success")], level, DEFAULT_BOUNDS)
            else:
                g[m] = mean_ci([r.get(m) for r in ok], level, BOUNDS.get(m, DEFAULT_BOUNDS))
        out.append(g)
    return out


def coverage_by_lookahead(rows) -> dict:
    """{look-ahead (s): {'mean', 'lo', 'hi', 'n'}}: the pooled coverage of rows' coverage_lookahead counts."""
    inside: dict = defaultdict(int)
    total: dict = defaultdict(int)
    for r in rows:
        cells = r.get("coverage_lookahead") or {}
        if isinstance(cells, str):
            cells = json.loads(cells)
        for tau, (k, n) in cells.items():
            inside[float(tau)] += k
            total[float(tau)] += n
    return {tau: wilson_ci(inside[tau], total[tau]) for tau in sorted(total)}


# -- tables -------------------------------------------------------------------------------------------------------

def _num(v, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf"
        if v == 0:
            return "0"
        return f"{v:.{digits}g}" if abs(v) < 1000 else f"{v:.0f}"
    return str(v)


def _cell(stat: dict, metric: str, ci: bool = True) -> str:
    if not isinstance(stat, dict):
        return _num(stat)
    if stat["mean"] is None:
        return "-"
    if metric in RATES or metric in ("coverage",):
        text = f"{100 * stat['mean']:.0f} %"
        if ci and stat["lo"] is not None:
            text += f" [{100 * stat['lo']:.0f}, {100 * stat['hi']:.0f}]"
        return text
    text = _num(stat["mean"])
    if ci and stat["lo"] is not None:
        text += f" [{_num(stat['lo'])}, {_num(stat['hi'])}]"
    return text


HEADERS = {"collision_moving": "collision (robot moving)"}


def markdown_table(groups, by, metrics, ci: bool = True, headers: dict | None = None) -> str:
    """A Markdown table of `summarize` groups: the group columns, n, then 'mean [95 % CI]' per metric."""
    headers = {**HEADERS, **(headers or {})}
    names = [headers.get(c, c) for c in by] + ["n"] + [
        headers.get(m, m + (f" ({UNITS[m]})" if m in UNITS else "")) for m in metrics]
    lines = ["| " + " | ".join(names) + " |", "|" + "|".join("---" for _ in names) + "|"]
    for g in groups:
        cells = [_group_value(g.get(c)) for c in by] + [str(g["episodes"]) + (f" ({g['errors']} err)" if g["errors"]
                                                                              else "")]
        cells += [_cell(g.get(m), m, ci) for m in metrics]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _group_value(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return _num(v)


def _is_recorded(label) -> bool:
    from .recorded import SCENES
    return isinstance(label, str) and label.split("#")[0] in SCENES and "#" in label


def _scene(label: str) -> str:
    return label.split("#")[0]


CLOSED_LOOP_METRICS = ("success", "collision", "collision_moving", "time_to_goal", "min_distance",
                       "planning_time_mean", "prediction_time_mean", "coverage", "conservativeness")


def base_value(rows, column):
    """The value an axis column takes most often in `rows` (its base: the value of the every-predictor grid),
    None if it never has one."""
    counts: dict = {}
    for r in rows:
        if r.get(column) is not None:
            key = json.dumps(r[column], sort_keys=True)
            counts[key] = counts.get(key, 0) + 1
    if not counts:
        return None
    return json.loads(max(counts, key=counts.get))


def at_base(rows, axes, keep=()):
    """The rows whose axis values (except those in `keep`) are their scenario's base values (or None)."""
    out = []
    for s in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == s]
        base = {a: base_value(mine, a) for a in axes if a not in keep}
        out += [r for r in mine if all(r.get(a) is None or r.get(a) == v for a, v in base.items())]
    return out


def closed_loop_tables(rows, axes) -> str:
    """The tables of the scenario files' episodes: every scenario at its base settings (a row per predictor and
    planner), then one table per scenario and axis that varies there (the other axes at their base)."""
    rows = [r for r in rows if not _is_recorded(r["scenario"])]
    if not rows:
        return ""
    metrics = CLOSED_LOOP_METRICS
    base = at_base(rows, axes)
    groups = summarize(base, ["scenario", "predictor", "planner"], metrics)
    order = list(dict.fromkeys(r["scenario"] for r in rows))
    groups.sort(key=lambda g: (order.index(g["scenario"]), _sort_key(g["predictor"]), _sort_key(g["planner"])))
    parts = ["**Every scenario, each predictor with each planner** (base settings)\n\n"
             + markdown_table(groups, ["scenario", "predictor", "planner"], metrics)]
    for s in order:
        mine = [r for r in rows if r["scenario"] == s]
        for a in axes:
            values = {json.dumps(r.get(a)) for r in mine if r.get(a) is not None}
            if len(values) < 2:
                continue
            sub = [r for r in at_base(mine, axes, keep=(a,)) if r.get(a) is not None]
            by = ["predictor", "planner", a]
            g = sorted(summarize(sub, by, metrics), key=lambda g: [_sort_key(g.get(c)) for c in by])
            parts.append(f"**{s}: against {a}**\n\n" + markdown_table(g, by, metrics))
    return "\n\n".join(parts)


def _sort_key(v):
    order = {"bafrs": 0, "bayes": 1, "frs": 2, "nlp": 0, "spline": 1}
    if isinstance(v, str):
        return (0, order.get(v, 9), v)
    if v is None:
        return (1, 0, "")
    if isinstance(v, (int, float)):
        return (0, v, "")
    return (2, 0, json.dumps(v))


def recorded_tables(rows) -> str:
    """The recorded-pedestrian tables: overall per predictor and planner, per scene, and coverage by look-ahead."""
    rec = [dict(r, scene=_scene(r["scenario"])) for r in rows if _is_recorded(r["scenario"])]
    if not rec:
        return ""
    metrics = ("success", "collision", "collision_moving", "min_distance", "time_to_goal", "coverage",
               "conservativeness")
    overall = sorted(summarize(rec, ["predictor", "planner"], metrics),
                     key=lambda g: (_sort_key(g["predictor"]), _sort_key(g["planner"])))
    windows = len({r["scenario"] for r in rec})
    parts = [f"**Overall** ({windows} windows of {len({r['scene'] for r in rec})} scenes)\n\n"
             + markdown_table(overall, ["predictor", "planner"], metrics)]
    # per scene: predictor x planner
    per_scene = sorted(summarize(rec, ["scene", "predictor", "planner"], metrics),
                       key=lambda g: (g["scene"], _sort_key(g["predictor"]), _sort_key(g["planner"])))
    parts.append("**Per scene**\n\n" + markdown_table(per_scene, ["scene", "predictor", "planner"], metrics,
                                                         ci=False))
    # prediction quality per predictor (independent of the planner: people do not react)
    pred = sorted(summarize(rec, ["predictor"], ("coverage", "conservativeness")),
                  key=lambda g: _sort_key(g["predictor"]))
    look = {p: coverage_by_lookahead([r for r in rec if r["predictor"] == p and r.get("status") == "ok"])
            for p in [g["predictor"] for g in pred]}
    taus = sorted({t for d in look.values() for t in d})
    head = ["predictor", "n", "coverage (episode mean)", "conservativeness (area / full FRS)"] + [
        f"coverage at +{t:g} s" for t in taus]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for g in pred:
        cells = [g["predictor"], str(g["episodes"]), _cell(g["coverage"], "coverage"),
                 _cell(g["conservativeness"], "conservativeness")]
        cells += [_cell(look[g["predictor"]].get(t, {"mean": None}), "coverage", ci=False) for t in taus]
        lines.append("| " + " | ".join(cells) + " |")
    parts.append("**Prediction of the recorded people** (all windows, both planners)\n\n" + "\n".join(lines))
    return "\n\n".join(parts)


# -- figures -------------------------------------------------------------------------------------------------------

def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


_COLOURS = {"bafrs": "tab:blue", "bayes": "tab:red", "frs": "tab:gray"}
_STYLES = {"nlp": "-", "spline": "--"}


def plot_against(rows, x: str, scenario: str, path, metrics=PLOT_METRICS) -> Path | None:
    """One figure of `metrics` against the axis column `x` (δ or prior) for one scenario: a line with 95 % error
    bars per predictor + planner that varies with x, a horizontal line with a shaded 95 % band for those that
    do not (e.g. the Bayesian and FRS predictors against δ). None if x takes fewer than two values there."""
    mine = [r for r in rows if r["scenario"] == scenario and r.get("status") == "ok"]
    xs = sorted({r.get(x) for r in mine if isinstance(r.get(x), (int, float)) and not isinstance(r.get(x), bool)})
    if len(xs) < 2:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.3 * len(metrics), 3.0), squeeze=False)
    combos = sorted({(r["predictor"], r["planner"]) for r in mine}, key=lambda c: (_sort_key(c[0]), _sort_key(c[1])))
    dodge = 0.012 * (xs[-1] - xs[0])      # spread the error bars of the combinations a little along x
    for ax, (m, title) in zip(axes[0], metrics):
        for k, (pred, plan) in enumerate(combos):
            sub = [r for r in mine if r["predictor"] == pred and r["planner"] == plan]
            colour, style = _COLOURS.get(pred, None), _STYLES.get(plan, ":")
            label = f"{pred} + {plan}"
            varying = [r for r in sub if r.get(x) in xs]
            if len({r.get(x) for r in varying}) >= 2:
                groups = sorted(summarize(varying, [x], (m,)), key=lambda g: g[x])
                gx = [g[x] + (k - (len(combos) - 1) / 2) * dodge for g in groups if g[m]["mean"] is not None]
                gy = [g[m]["mean"] for g in groups if g[m]["mean"] is not None]
                lo = [max(0.0, g[m]["mean"] - (g[m]["lo"] if g[m]["lo"] is not None else g[m]["mean"]))
                      for g in groups if g[m]["mean"] is not None]
                hi = [max(0.0, (g[m]["hi"] if g[m]["hi"] is not None else g[m]["mean"]) - g[m]["mean"])
                      for g in groups if g[m]["mean"] is not None]
                ax.errorbar(gx, gy, yerr=[lo, hi], color=colour, linestyle=style, marker="o", ms=3, capsize=2,
                            label=label)
            else:
                g = summarize(sub, [], (m,))[0][m]
                if g["mean"] is None:
                    continue
                ax.axhline(g["mean"], color=colour, linestyle=style, lw=1, label=label)
                if g["lo"] is not None and m not in RATES:
                    ax.axhspan(g["lo"], g["hi"], color=colour, alpha=0.08)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel({"delta": "δ (1/rad)", "prior": "prior P(λ₁)"}.get(x, x), fontsize=8)
        ax.tick_params(labelsize=7)
        if m in RATES:
            ax.set_ylim(-0.05, 1.05)
    axes[0][0].legend(fontsize=6, loc="best")
    fig.suptitle(f"{scenario}: against {x} (mean and 95 % CI over seeds)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_rates(rows, path, scenarios=None, axes=()) -> Path | None:
    """Success and collision rates (95 % Wilson bars) per predictor + planner, one panel per scenario, at the
    scenarios' base settings (`at_base` over the axis columns `axes`)."""
    ok = at_base([r for r in rows if r.get("status") == "ok" and not _is_recorded(r["scenario"])], axes)
    scenarios = scenarios or list(dict.fromkeys(r["scenario"] for r in ok))
    if not scenarios:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(scenarios), figsize=(3.2 * len(scenarios), 3.0), squeeze=False)
    for ax, s in zip(axes[0], scenarios):
        mine = [r for r in ok if r["scenario"] == s]
        groups = sorted(summarize(mine, ["predictor", "planner"], ("success", "collision")),
                        key=lambda g: (_sort_key(g["predictor"]), _sort_key(g["planner"])))
        for k, (m, colour) in enumerate((("success", "tab:green"), ("collision", "tab:red"))):
            xs = [i + (k - 0.5) * 0.38 for i in range(len(groups))]
            ys = [g[m]["mean"] or 0.0 for g in groups]
            err = [[max(0.0, y - (g[m]["lo"] if g[m]["lo"] is not None else y)) for y, g in zip(ys, groups)],
                   [max(0.0, (g[m]["hi"] if g[m]["hi"] is not None else y) - y) for y, g in zip(ys, groups)]]
            ax.bar(xs, ys, width=0.38, color=colour, yerr=err, capsize=2, label=m)
        ax.set_xticks(range(len(groups)), [f"{g['predictor']}\n{g['planner']}" for g in groups], fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_title(s, fontsize=9)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_recorded(rows, path) -> Path | None:
    """Recorded people: coverage against look-ahead per predictor, and coverage vs conservativeness per scene."""
    rec = [r for r in rows if r.get("status") == "ok" and _is_recorded(r["scenario"])]
    if not rec:
        return None
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    for pred in sorted({r["predictor"] for r in rec}, key=_sort_key):
        look = coverage_by_lookahead([r for r in rec if r["predictor"] == pred])
        taus = list(look)
        a1.plot(taus, [look[t]["mean"] for t in taus], marker="o", ms=3, color=_COLOURS.get(pred), label=pred)
        a1.fill_between(taus, [look[t]["lo"] for t in taus], [look[t]["hi"] for t in taus],
                        color=_COLOURS.get(pred), alpha=0.15)
        for g in summarize([r for r in rec if r["predictor"] == pred], ["scenario"], ("coverage", "conservativeness")):
            if g["coverage"]["mean"] is not None and g["conservativeness"]["mean"] is not None:
                a2.scatter(g["conservativeness"]["mean"], g["coverage"]["mean"], s=12, color=_COLOURS.get(pred))
        a2.scatter([], [], color=_COLOURS.get(pred), label=pred)
    a1.set_xlabel("look-ahead (s)")
    a1.set_ylabel("share of true positions inside")
    a1.set_ylim(0, 1.02)
    a1.set_title("coverage of the recorded people", fontsize=9)
    a1.legend(fontsize=7)
    a2.set_xlabel("predicted area / full FRS area")
    a2.set_ylabel("coverage")
    a2.set_ylim(0, 1.02)
    a2.set_title("per window and predictor", fontsize=9)
    a2.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# -- everything --------------------------------------------------------------------------------------------------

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
    """Write OUT/summary.csv, OUT/summary.md and OUT/figures/*.png from OUT/results.csv; returns their paths."""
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
    """Replace the text between BEGIN and END markers in `doc` with `text` (figure links prefixed)."""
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


if __name__ == "__main__":
    sys.exit(main())
