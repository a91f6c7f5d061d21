"""Statistics of a sweep's rows: Student t and Wilson intervals, per-group summaries, coverage by look-ahead,
and the constants they use (which metrics are rates, their ranges and units)."""
from __future__ import annotations

import json
import math
from collections import defaultdict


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


def t_quantile(p: float, dof: int) -> float:
    """The p-quantile of Student's t with `dof` degrees of freedom."""
    from scipy import stats
    return float(stats.t.ppf(p, dof))


def mean_ci(values, level: float = 0.95, bounds=(-math.inf, math.inf)) -> dict:
    """The mean of the defined values with its Student t interval.

    Parameters
    ----------
    values : iterable of float or None
        Values; None and nan are left out.
    level : float
        Confidence level of the interval, in (0, 1).
    bounds : tuple of float
        (low, high): the metric's range, to which the interval is cut.

    Returns
    -------
    dict
        {"mean", "lo", "hi", "n"}: lo = hi = None for n < 2 (or an infinite value), everything but n None for
        n = 0.
    """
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
    """The share k / n with its Wilson score interval.

    Parameters
    ----------
    k : int
        Successes.
    n : int
        Trials.
    level : float
        Confidence level, in (0, 1).

    Returns
    -------
    dict
        {"mean", "lo", "hi", "n"} with mean = k / n and 0 <= lo <= mean <= hi <= 1; None values for n = 0.
    """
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
    """Summary statistics per group of rows.

    Parameters
    ----------
    rows : list of dict
        Result rows (from `read_results`).
    by : sequence of str
        Columns to group by.
    metrics : sequence of str
        Metrics to summarise: rates get a Wilson interval, the others a Student t interval (time_to_goal over
        the successful episodes only).
    level : float
        Confidence level, in (0, 1).

    Returns
    -------
    list of dict
        One dict per group, in first-seen order: the group's values of `by`, "episodes" (rows with status ok),
        "errors", and per metric a dict {"mean", "lo", "hi", "n"}.
    """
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
