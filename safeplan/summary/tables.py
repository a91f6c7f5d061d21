"""The Markdown tables of a sweep summary: every scenario at its base settings, one table per swept axis, the
recorded-pedestrian benchmark."""
from __future__ import annotations

import json
import math

from .stats import RATES, UNITS, coverage_by_lookahead, summarize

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
    from ..recorded import SCENES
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
