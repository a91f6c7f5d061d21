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
"""
from __future__ import annotations

import math

import numpy as np

from reach import reach_disk

from .robot import arc_displacement


#: Metres added to the goal tolerance when scoring a log: the simulator ends an episode where the chord between
#: two logged states crosses the tolerance circle, and the arc there may lie outside it by up to its sagitta
#: (under 0.5 mm at the default limits).
GOAL_SLACK = 1e-3
#: Metres added to R + rho when scoring contacts: an episode stopped at the first contact ends touching.
CONTACT_SLACK = 1e-6


# -- geometry of the logged trajectories ------------------------------------------------------------------

def robot_positions_at(times, states, controls, query) -> np.ndarray:
    """Exact robot positions (Q, 2) at `query` times from a log (times (M,), states (M, >=3), controls (M-1, 2))."""
    times = np.asarray(times, dtype=float)
    states = np.asarray(states, dtype=float)
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    q = np.clip(np.asarray(query, dtype=float).reshape(-1), times[0], times[-1])
    if len(controls) == 0:
        return np.repeat(states[:1, :2], len(q), axis=0)
    j = np.clip(np.searchsorted(times, q, side="right") - 1, 0, len(controls) - 1)
    dx, dy, _ = arc_displacement(states[j, 2], controls[j, 0], controls[j, 1], q - times[j])
    return np.column_stack([states[j, 0] + dx, states[j, 1] + dy])


def _interp(times, values, query):
    return np.stack([np.interp(query, times, values[:, k]) for k in range(values.shape[1])], axis=-1)


def relative_motion(times, states, controls, human_times, human_positions, human_active=None, t_end=None):
    """The robot-minus-person relative position on every interval of the merged knot grid within [t0, t_end].

    Returns (grid (G,), rel (G, 2) = r - h at the grid, sagitta (G-1,), present (G-1,) bool: the person is there
    over the whole interval). Between grid points both the robot's chord and the person move linearly.
    """
    times = np.asarray(times, dtype=float)
    t0 = times[0]
    t1 = times[-1] if t_end is None else min(float(t_end), times[-1])
    ht = np.asarray(human_times, dtype=float)
    hp = np.asarray(human_positions, dtype=float)
    grid = np.unique(np.concatenate([times[(times >= t0) & (times <= t1)], ht[(ht > t0) & (ht < t1)], [t0, t1]]))
    r = robot_positions_at(times, states, controls, grid)
    h = _interp(ht, hp, grid)
    rel = r - h
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    if len(grid) > 1 and len(controls):
        mid = (grid[:-1] + grid[1:]) / 2
        j = np.clip(np.searchsorted(times, mid, side="right") - 1, 0, len(controls) - 1)
        dur = np.diff(grid)
        arc = controls[j, 0] * dur
        turn = np.abs(controls[j, 1] * dur)
        sag = np.where(turn > 1e-12, arc * 2 * np.sin(turn / 4) ** 2 / np.maximum(turn, 1e-12), 0.0)
    else:
        sag = np.zeros(max(len(grid) - 1, 0))
    if human_active is None:
        present = np.ones(max(len(grid) - 1, 0), dtype=bool)
    else:
        act = np.asarray(human_active, dtype=float)
        a = np.interp(grid, ht, act) >= 1.0 - 1e-9
        present = a[:-1] & a[1:]
    return grid, rel, sag, present


def _present_at(t: float, human_times, human_active) -> bool:
    """Whether the person is present at time t (s) (always, when there is no presence record)."""
    if human_active is None:
        return True
    return bool(np.interp(t, np.asarray(human_times, dtype=float), np.asarray(human_active, dtype=float))
                >= 1.0 - 1e-9)


def _segment_min(p, q):
    """Minimum over tau in [0, 1] of |p + tau (q - p)| for rows p, q (N, 2): (distance (N,), tau (N,))."""
    d = q - p
    dd = np.einsum("ij,ij->i", d, d)
    tau = np.where(dd > 0, np.clip(-np.einsum("ij,ij->i", p, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0), 0.0)
    closest = p + tau[:, None] * d
    return np.hypot(closest[:, 0], closest[:, 1]), tau


def min_distance(times, states, controls, human_times, human_positions, human_active=None, t_end=None):
    """(distance, time): the continuous-time minimum of the centre-to-centre distance (m) minus the sagitta
    bound, and when it happens; (inf, nan) if the person is never present."""
    grid, rel, sag, present = relative_motion(times, states, controls, human_times, human_positions,
                                              human_active, t_end)
    if len(grid) < 2:  # a log of one time (an episode that ended at its start): the distance then
        if len(grid) == 1 and _present_at(grid[0], human_times, human_active):
            return float(np.hypot(*rel[0])), float(grid[0])
        return math.inf, math.nan
    dist, tau = _segment_min(rel[:-1], rel[1:])
    dist = np.where(present, dist - sag, np.inf)
    if not np.any(np.isfinite(dist)):
        return math.inf, math.nan
    k = int(np.argmin(dist))
    return float(max(dist[k], 0.0)), float(grid[k] + tau[k] * (grid[k + 1] - grid[k]))


def first_time_within(times, states, controls, human_times, human_positions, distance: float,
                      human_active=None, t_end=None):
    """The first time (s) the centre-to-centre distance drops below `distance` (continuous), or None."""
    grid, rel, sag, present = relative_motion(times, states, controls, human_times, human_positions,
                                              human_active, t_end)
    if len(grid) < 2:  # a log of one time (an episode that ended at its start): within then, or never
        if len(grid) == 1 and _present_at(grid[0], human_times, human_active) and np.hypot(*rel[0]) < distance:
            return float(grid[0])
        return None
    dist, _ = _segment_min(rel[:-1], rel[1:])
    hit = np.flatnonzero(present & (dist - sag < distance))
    if len(hit) == 0:
        return None
    k = int(hit[0])
    p, d = rel[k], rel[k + 1] - rel[k]
    a, b, c = d @ d, 2 * p @ d, p @ p - (distance + sag[k]) ** 2
    if c <= 0 or a <= 0:
        tau = 0.0
    else:
        disc = max(b * b - 4 * a * c, 0.0)
        tau = min(max((-b - math.sqrt(disc)) / (2 * a), 0.0), 1.0)
    return float(grid[k] + tau * (grid[k + 1] - grid[k]))


def time_within(times, states, controls, human_times, human_positions, distance: float, human_active=None,
                t_end=None) -> float:
    """Total time (s) with the centre-to-centre distance below `distance`, exact per linear interval."""
    grid, rel, _, present = relative_motion(times, states, controls, human_times, human_positions,
                                            human_active, t_end)
    if len(grid) < 2 or distance <= 0:
        return 0.0
    p = rel[:-1]
    d = rel[1:] - rel[:-1]
    a = np.einsum("ij,ij->i", d, d)
    b = 2 * np.einsum("ij,ij->i", p, d)
    c = np.einsum("ij,ij->i", p, p) - distance ** 2
    frac = np.zeros(len(p))
    flat = a <= 1e-18
    frac[flat] = (c[flat] < 0).astype(float)
    disc = b * b - 4 * a * c
    ok = ~flat & (disc > 0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    lo = np.clip((-b - sq) / np.where(ok, 2 * a, 1.0), 0.0, 1.0)
    hi = np.clip((-b + sq) / np.where(ok, 2 * a, 1.0), 0.0, 1.0)
    frac[ok] = (hi - lo)[ok]
    return float(np.sum(frac * np.diff(grid) * present))


def path_length(times, controls) -> float:
    """Exact arc length (m): sum_j v_j (t_{j+1} - t_j)."""
    controls = np.asarray(controls, dtype=float).reshape(-1, 2)
    return float(np.sum(controls[:, 0] * np.diff(np.asarray(times, dtype=float))))


def jerk(positions, h: float) -> float:
    """Mean magnitude (m/s^3) of the third finite difference of positions (K, 2) sampled every h seconds."""
    p = np.asarray(positions, dtype=float)
    if len(p) < 4:
        return 0.0
    j = (p[3:] - 3 * p[2:-1] + 3 * p[1:-2] - p[:-3]) / h ** 3
    return float(np.mean(np.hypot(j[:, 0], j[:, 1])))


def resampled_positions(times, states, controls, h: float) -> np.ndarray:
    """Exact robot positions every h seconds on [t0, T] (the last sample at or before T)."""
    times = np.asarray(times, dtype=float)
    n = int(math.floor((times[-1] - times[0]) / h + 1e-9))
    return robot_positions_at(times, states, controls, times[0] + h * np.arange(n + 1))


def goal_time(times, states, controls, goal, tolerance: float):
    """The first time (s) the robot centre is within `tolerance` of `goal` (continuous, on the chords), or None."""
    times = np.asarray(times, dtype=float)
    g = np.asarray(goal, dtype=float)
    return first_time_within(times, states, controls, times, np.repeat(g[None, :], len(times), axis=0),
                             tolerance + GOAL_SLACK)


def summary(values) -> dict:
    """{'mean': ..., 'max': ...} of a list of numbers (None when empty)."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if len(v) == 0:
        return {"mean": None, "max": None}
    return {"mean": float(v.mean()), "max": float(v.max())}


# -- the predictor metrics ----------------------------------------------------------------------------------

def coverage_pairs(episode):
    """Per (step, person, predicted time tau > t_k) with the person present at tau:
    rows (t_k, i, tau, inside, area, frs_area)."""
    rows = []
    sc = episode.scenario
    r0 = float(sc.predictor.r0)
    for step in episode.steps:
        for i, hs in enumerate(step.humans):
            occ = hs.occupancy
            if occ is None:
                continue
            v = float(sc.humans[i].model.speed)
            for j in range(1, len(occ.times)):
                tau = float(occ.times[j])
                if tau > episode.human_times[-1] + 1e-9 or not episode.human_present(i, tau):
                    continue
                p = episode.human_position(i, tau)
                inside = bool(occ.contains(p[None, :], tau)[0])
                area = float(occ.sets[j].area)
                frs = reach_disk(p, r0 + v * (tau - step.t)).area     # the centre does not change the area
                rows.append((step.t, i, tau, inside, area, frs))
    return rows


def coverage(episode) -> float | None:
    """Share of the true future positions inside the predicted set at their time (see the module docstring).

    Over every pair (step k, person i, predicted time tau > t_k) with the person present at tau: the fraction
    with h_i(tau) inside the predicted set at tau.

    Parameters
    ----------
    episode : safeplan.Episode
        A logged episode with its predictions.

    Returns
    -------
    float or None
        The share, in [0, 1]; None when there is no such pair (nothing was predicted).
    """
    rows = coverage_pairs(episode)
    if not rows:
        return None
    return float(np.mean([r[3] for r in rows]))


def conservativeness(episode) -> float | None:
    """Mean predicted area over the full FRS area at the same time (see the module docstring).

    sum over the coverage pairs of area(set at tau) / sum of area(reach_disk(r0 + v_i (tau - t_k))), the disk
    of a person of model speed v_i (m/s) grown from a disk of radius `predictor.r0` (m); area-weighted, so the
    long look-aheads dominate.

    Parameters
    ----------
    episode : safeplan.Episode
        A logged episode with its predictions.

    Returns
    -------
    float or None
        The ratio (1 for the full FRS clipped to that disk, smaller for tighter predictors); None when there is
        no pair.
    """
    rows = coverage_pairs(episode)
    if not rows:
        return None
    return float(sum(r[4] for r in rows) / sum(r[5] for r in rows))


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
