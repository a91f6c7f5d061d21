"""Episode metrics, each defined once here (SocNavBench and CrowdNav use the same ones).

Notation: the robot's centre r(t) follows exact Dubins arcs between the logged times t_0 < ... < t_M (control
(v_j, omega_j) held over [t_j, t_{j+1}]); person i's centre h_i(t) is linear between its knots; R is the robot
radius, rho_i the person's; the episode ends at T = t_M. All distances are metres, times seconds.

- success = reached_goal and not collision.
- reached_goal: |r(t) - g| <= goal_tolerance for some t <= T; time_to_goal = the first such t (None if never).
- collision: min over i and t in [0, T] (while i is present) of |r(t) - h_i(t)| <= R + rho_i, checked in
  continuous time: on every interval between consecutive robot or human knots the relative motion of the
  robot's chord and the person is linear, so its minimum distance is exact, and the robot's distance from
  its chord is at most the arc's sagitta s = v dt 2 sin^2(omega dt / 4) / (omega dt), which is subtracted
  (a lower bound; s < 1 mm at the default limits and dt = 0.05 s).
- min_distance_i = that continuous minimum of the centre-to-centre distance |r(t) - h_i(t)|;
  min_clearance = min_i (min_distance_i - R - rho_i) (negative: the disks overlapped).
- time_in_personal_space = sum_i measure{t in [0, T] : |r(t) - h_i(t)| < personal_space} (exact per linear
  interval: the roots of a quadratic; the sagitta is ignored here).
- path_length = sum_j v_j (t_{j+1} - t_j) (the exact arc length).
- jerk = mean_k |r'''(t_k)|, from the positions resampled every h = robot dt on [0, T] with the third finite
  difference (r_{k+3} - 3 r_{k+2} + 3 r_{k+1} - r_k) / h^3 (m/s^3); exact for cubic paths. For piecewise-constant
  controls it grows as h shrinks, so compare episodes at the same h.
- planning_time: per step, the wall time of `planner.plan`; prediction_time: per step, the summed wall time of
  `predictor.predict` over the people predicted; step_time = both; each reported as mean and max over steps.
- coverage = (number of pairs (step k, person i, predicted time tau > t_k) with h_i(tau) inside the predicted
  set at tau) / (number of such pairs where the person is present at tau): how often the true future was inside.
- conservativeness = sum over the same pairs of area(set at tau) / sum of area(reach_disk(r0 + v_i (tau - t_k))):
  the predicted area over the full FRS's (the exact disk of a person of model speed v_i from a disk of radius
  r0, as `reach.reach_disk` draws it: the polygon predictions are clipped to, at most 0.1 % larger in area than
  pi r^2), area-weighted so the long look-aheads that matter to a planner dominate; 1 for the full FRS clipped
  to that disk (a bit more unclipped, with its grid margin), smaller for tighter predictors.

The metrics read the episode's typed `safeplan.scenario.Scenario` (`episode.scenario`): robot radius, goal and
goal tolerance, `run.personal_space`, `predictor.r0` and each person's model speed.

The metrics live by family in `safeplan.metrics_proximity` (distances to people), `safeplan.metrics_path` (the
robot's path) and `safeplan.metrics_prediction` (coverage, conservativeness); every name stays importable from
here.
"""
from __future__ import annotations

import math

import numpy as np

from .metrics_path import GOAL_SLACK, goal_time, jerk, path_length, resampled_positions
from .metrics_prediction import conservativeness, coverage, coverage_pairs
from .metrics_proximity import (
    _interp,
    _present_at,
    _segment_min,
    first_time_within,
    min_distance,
    relative_motion,
    robot_positions_at,
    time_within,
)

__all__ = ["CONTACT_SLACK", "GOAL_SLACK", "METRICS", "compute_metrics", "conservativeness", "coverage",
           "coverage_pairs", "first_time_within", "format_table", "goal_time", "jerk", "min_distance",
           "path_length", "relative_motion", "resampled_positions", "robot_positions_at", "summary",
           "time_within", "transpose_table"]
# private helpers moved to safeplan.metrics_proximity, importable from here as before
_MOVED = (_interp, _present_at, _segment_min)

#: Metres added to R + rho when scoring contacts: an episode stopped at the first contact ends touching.
CONTACT_SLACK = 1e-6


def summary(values) -> dict:
    """{'mean': ..., 'max': ...} of a list of numbers (None when empty)."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if len(v) == 0:
        return {"mean": None, "max": None}
    return {"mean": float(v.mean()), "max": float(v.max())}


# -- the per-episode table ------------------------------------------------------------------------------------

#: The metrics `compute_metrics` returns, in table order, with their units.
METRICS = (
    ("success", ""), ("collision", ""), ("reached_goal", ""), ("time_to_goal", "s"), ("path_length", "m"),
    ("min_distance", "m"), ("min_clearance", "m"), ("time_in_personal_space", "s"), ("jerk", "m/s^3"),
    ("planning_time_mean", "s"), ("planning_time_max", "s"), ("prediction_time_mean", "s"),
    ("prediction_time_max", "s"), ("step_time_mean", "s"), ("step_time_max", "s"), ("coverage", ""),
    ("conservativeness", ""), ("steps", ""), ("plans_not_ok", ""),
)


def compute_metrics(episode, personal_space: float | None = None) -> dict:
    """Every metric of one episode (see the module docstring for each definition).

    Parameters
    ----------
    episode : safeplan.Episode
        A logged episode; the robot radius, goal, goal tolerance, `run.personal_space`, `predictor.r0` and the
        people's model speeds are read from `episode.scenario`.
    personal_space : float or None, optional
        The personal-space distance (m) for `time_in_personal_space`; None (default) uses the scenario's
        `run.personal_space`.

    Returns
    -------
    dict
        A flat JSON-ready dict (None = undefined) with the keys of `METRICS`: success, collision,
        reached_goal (bool), time_to_goal (s), path_length (m), min_distance and min_clearance (m),
        time_in_personal_space (s), jerk (m/s^3), planning/prediction/step time mean and max (s), coverage,
        conservativeness, steps and plans_not_ok (counts); plus 'per_human': name -> {min_distance (m),
        min_distance_time (s), min_clearance (m), time_in_personal_space (s), first_collision_time (s or
        None)}.
    """
    sc = episode.scenario
    R = float(sc.robot.radius)
    ps = float(sc.run.personal_space if personal_space is None else personal_space)
    t_end = float(episode.times[-1])
    per_human = {}
    collision = False
    ttotal = 0.0
    dmin, cmin = math.inf, math.inf
    for i, name in enumerate(episode.human_names):
        args = (episode.times, episode.states, episode.controls, episode.human_times, episode.human_positions[i])
        act = episode.human_active[i]
        d, t_d = min_distance(*args, human_active=act, t_end=t_end)
        rho = float(episode.human_radii[i])
        hit = first_time_within(*args, R + rho + CONTACT_SLACK, human_active=act, t_end=t_end)
        tin = time_within(*args, ps, human_active=act, t_end=t_end)
        per_human[name] = {"min_distance": _finite(d), "min_distance_time": _finite(t_d),
                           "min_clearance": _finite(d - R - rho), "time_in_personal_space": tin,
                           "first_collision_time": hit}
        collision |= hit is not None
        ttotal += tin
        dmin = min(dmin, d)
        cmin = min(cmin, d - R - rho)
    t_goal = goal_time(episode.times, episode.states, episode.controls, sc.robot.goal, float(sc.robot.goal_tolerance))
    h = float(sc.robot.dt)
    plan_t = [s.plan_time for s in episode.steps]
    pred_t = [s.predict_time for s in episode.steps]
    step_t = [a + b for a, b in zip(plan_t, pred_t)]
    ps_, pp_, st_ = summary(plan_t), summary(pred_t), summary(step_t)
    rows = coverage_pairs(episode)
    out = {
        "success": bool(t_goal is not None and not collision),
        "collision": bool(collision),
        "reached_goal": t_goal is not None,
        "time_to_goal": t_goal,
        "path_length": path_length(episode.times, episode.controls),
        "min_distance": _finite(dmin),
        "min_clearance": _finite(cmin),
        "time_in_personal_space": ttotal,
        "jerk": jerk(resampled_positions(episode.times, episode.states, episode.controls, h), h),
        "planning_time_mean": ps_["mean"], "planning_time_max": ps_["max"],
        "prediction_time_mean": pp_["mean"], "prediction_time_max": pp_["max"],
        "step_time_mean": st_["mean"], "step_time_max": st_["max"],
        "coverage": float(np.mean([r[3] for r in rows])) if rows else None,
        "conservativeness": float(sum(r[4] for r in rows) / sum(r[5] for r in rows)) if rows else None,
        "steps": len(episode.steps),
        "plans_not_ok": int(sum(1 for s in episode.steps if s.plan.get("status") not in ("ok", "fallback"))),
        "per_human": per_human,
    }
    return out


def _finite(x):
    return float(x) if x is not None and math.isfinite(x) else None


def _format_cell(v, wide: bool = True) -> str:
    """A metric value as table text: '-' for None, yes/no, 3 significant digits (whole numbers from 1000 on
    when `wide`)."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.0f}" if wide and abs(v) >= 1000 else f"{v:.3g}"
    return str(v)


def _markdown(head: list, cells: list) -> str:
    """A Markdown table of a header row and rows of cell texts, columns padded to their widest cell."""
    w = [max(len(h), *(len(row[k]) for row in cells)) for k, h in enumerate(head)]
    lines = ["| " + " | ".join(h.ljust(w[k]) for k, h in enumerate(head)) + " |",
             "|" + "|".join("-" * (x + 2) for x in w) + "|"]
    lines += ["| " + " | ".join(v.ljust(w[k]) for k, v in enumerate(row)) + " |" for row in cells]
    return "\n".join(lines)


def format_table(rows: list, columns=None) -> str:
    """A Markdown table of metric dicts (one row per dict; 'label' first if present)."""
    if not rows:
        return "(no episodes)"
    cols = columns or (["label"] if "label" in rows[0] else []) + [m for m, _ in METRICS if m in rows[0]]
    units = dict(METRICS)
    head = [c + (f" ({units[c]})" if units.get(c) else "") for c in cols]
    return _markdown(head, [[_format_cell(r.get(c)) for c in cols] for r in rows])


def transpose_table(rows: list, labels: list) -> str:
    """A Markdown table with one column per episode and one row per metric (good for a few episodes)."""
    units = dict(METRICS)
    names = [m for m, _ in METRICS if any(m in r for r in rows)]
    head = ["metric"] + list(labels)
    cells = [[m + (f" ({units[m]})" if units[m] else "")] + [_format_cell(r.get(m), wide=False) for r in rows]
             for m in names]
    return _markdown(head, cells)
