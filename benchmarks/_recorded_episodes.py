"""What the saved episodes of the recorded closed-loop sweeps say (benchmarks/recorded_closed_loop.py): the plan
statuses over all replans, and for every first contact the plan before it, whether the person was predicted,
whether the robot already overlapped the prediction, whether the contact point lay inside it, and how long the
person had been in view (present and within the sensing range) before the contact."""
from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
from _recorded_rows import key_of, order, order_key

from safeplan.summary.stats import MOVING, mean_ci, wilson_ci
from safeplan.summary.tables import _cell

VERIFIED = ("ok", "fallback")
#: s: a person in view for less than this before the contact appeared next to the robot (the recordings annotate
#: people only inside the camera's area, so a person can appear within a metre of the robot): two replan periods,
#: the time a plan needs to see the person once and act; braking from 1 m/s at 1 m/s^2 takes as long again.
UNSEEN = 1.0


def in_view_for(ep, i: int, t: float) -> float:
    """Seconds person `i` of episode `ep` had been in view at time t (s): since the start of the last stretch of
    knots (ep.human_times, up to t) at which they were present and within the sensing range of the robot's
    centre; 0 when not in view at the last knot before t."""
    ht = np.asarray(ep.human_times, dtype=float)
    keep = ht <= t + 1e-9
    ht = ht[keep]
    pos = np.asarray(ep.human_positions[i], dtype=float)[keep]
    active = np.asarray(ep.human_active[i], dtype=bool)[keep] if ep.human_active is not None else \
        np.ones(len(ht), bool)
    robot = np.column_stack([np.interp(ht, ep.times, np.asarray(ep.states)[:, k]) for k in (0, 1)])
    seen = active & (np.hypot(*(pos - robot).T) <= float(ep.scenario.run.sensing_range))
    if len(seen) == 0 or not seen[-1]:
        return 0.0
    gaps = np.flatnonzero(~seen)
    first = int(gaps[-1]) + 1 if len(gaps) else 0
    return float(t - ht[first])


def _interp(times, positions, t) -> np.ndarray:
    return np.array([np.interp(t, times, positions[:, 0]), np.interp(t, times, positions[:, 1])])


def goal_crowd(ep) -> float:
    """The distance (m) from the goal to the nearest person present at the episode's last logged time (inf when
    nobody is): a goal inside a group of people standing there cannot be reached without entering their sets."""
    goal = np.asarray(ep.scenario.robot.goal, dtype=float)[:2]
    ht = np.asarray(ep.human_times, dtype=float)
    k = int(np.clip(np.searchsorted(ht, float(ep.times[-1])), 0, len(ht) - 1))
    pos = np.asarray(ep.human_positions, dtype=float)[:, k]
    here = np.asarray(ep.human_active, dtype=bool)[:, k] if ep.human_active is not None else np.ones(len(pos), bool)
    return float(np.min(np.hypot(*(pos[here] - goal).T))) if here.any() else float("inf")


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
    out = {"statuses": statuses, "contact": None, "goal_crowd": goal_crowd(ep),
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
                          "replan_speed": None if step is None else float(step.robot_state[3]),
                          "in_view": in_view_for(ep, i, float(t_hit))}
    return out


def diagnosis(rows) -> dict:
    """From each row's saved episode (FOLDER/episodes/<id>.npz): the Markdown tables "statuses" (plan statuses),
    "contacts" (every first contact), "timeouts" and the text "why" (empty strings without saved episodes), and
    "unseen": {group key: collisions with a person in view for less than UNSEEN s}, "unseen_ids": the episode ids
    of those collisions."""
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
                                         d["mean_speed"], d["goal_crowd"]))
        if d["contact"] is not None:
            contacts.append((r, d["contact"]))
    kinds = sorted({k for c in status_by.values() for k in c}, key=lambda k: (k not in VERIFIED, k))
    lines = ["| predictor | calibration | horizon (s) | planner | lead-in (s) | replans | verified plan | "
             + " | ".join(kinds) + " |", "|---|---|---|---|---|---|---|" + "---|" * len(kinds)]
    for key in sorted(status_by, key=order_key):
        c = status_by[key]
        n = sum(c.values())
        ver = wilson_ci(sum(c[k] for k in VERIFIED), n)
        lines.append("| " + " | ".join(key) + f" | {n} | {_cell(ver, 'success', ci=False)} | "
                     + " | ".join(f"{100 * c.get(k, 0) / n:.0f} %" for k in kinds) + " |")
    clines = [("| window | predictor | calibration | horizon (s) | planner | lead-in (s) | t (s) | robot speed (m/s) | plan before "
              "(replan at, s) | robot speed at the replan (m/s) | person predicted | robot inside its set at the "
              "replan | contact point inside the prediction | in view before (s) |"),
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r, c in sorted(contacts, key=lambda rc: order(rc[0]) + (rc[0]["scenario"],)):
        clines.append(f"| {r['scenario']} | " + " | ".join(key_of(r)) + f" | {c['t']:.1f} | "
                      f"{(r.get('contact_speed') or 0.0):.2f} | {c['status']} ({c['replan_t']:.1f}) | "
                      f"{c['replan_speed']:.2f} | "
                      f"{'yes' if c['predicted'] else 'no'} | {yes_no(c['overlapped'])} | {yes_no(c['inside'])} | "
                      f"{c['in_view']:.1f} |")
    tlines = [("| predictor | calibration | horizon (s) | planner | lead-in (s) | timeouts | distance left to the goal (m) | "
              "mean robot speed (m/s) | a person within 1 m of the goal at the end |"),
              "|---|---|---|---|---|---|---|---|---|"]
    for key in sorted(left, key=order_key):
        t = [x for x in left[key] if not x[0] and not x[1]]
        if t:
            tlines.append("| " + " | ".join(key) + f" | {len(t)} | "
                          f"{_cell(mean_ci([x[2] for x in t], bounds=(0, np.inf)), 'goal_left')} | "
                          f"{_cell(mean_ci([x[3] for x in t], bounds=(0, np.inf)), 'speed')} | "
                          f"{sum(x[4] < 1.0 for x in t)} of {len(t)} |")
    unseen = Counter(key_of(r) for r, c in contacts if c["in_view"] < UNSEEN)
    unseen_ids = {r["episode_id"] for r, c in contacts if c["in_view"] < UNSEEN}
    if not status_by:
        return {"statuses": "", "contacts": "", "timeouts": "", "why": "", "unseen": unseen, "unseen_ids": unseen_ids}
    return {"statuses": "\n".join(lines), "contacts": "\n".join(clines), "timeouts": "\n".join(tlines),
            "why": why_text(contacts, left), "unseen": unseen, "unseen_ids": unseen_ids}


def yes_no(value) -> str:
    return "-" if value is None else ("yes" if value else "no")


def why_text(contacts, left) -> str:
    """Counts behind the missed targets, over every saved episode: how the collisions came about and how far the
    timed-out episodes got."""
    n = len(contacts)
    if n == 0:
        return "No collision in any saved episode."
    moving = sum((r.get("contact_speed") or 0.0) > MOVING for r, _ in contacts)
    unseen = sum(c["in_view"] < UNSEEN for _, c in contacts)
    unseen_moving = sum(c["in_view"] < UNSEEN and (r.get("contact_speed") or 0.0) > MOVING for r, c in contacts)
    status = Counter(c["status"] for _, c in contacts)
    predicted = sum(c["predicted"] for _, c in contacts)
    inside = sum(bool(c["inside"]) for _, c in contacts)
    overlapped = sum(bool(c["overlapped"]) for _, c in contacts)
    moving_status = Counter(c["status"] for r, c in contacts if (r.get("contact_speed") or 0.0) > MOVING)
    timeouts = {k: [x for x in v if not x[0] and not x[1]] for k, v in left.items()}
    n_t = sum(len(v) for v in timeouts.values())
    spline_t = sum(len(v) for k, v in timeouts.items() if k[3] == "spline")
    per_planner = Counter(k[3] for k, v in left.items() for _ in v)
    lines = [(f"- {n} collisions in {sum(len(v) for v in left.values())} episodes; {moving} of them with the robot "
             f"moving (> {MOVING} m/s), {n - moving} with a person walking into a robot that had stopped."),
             "- The plan of the replan before the contact: " + ", ".join(f"{k} {v}" for k, v in status.most_common())
             + (" (with the robot moving: " + ", ".join(f"{k} {v}" for k, v in moving_status.most_common()) + ")"
                if moving_status else "")
             + f". The robot disk already overlapped the colliding person's predicted set at that replan in "
             f"{overlapped} of {n}: then no plan can be verified, and the planner returns the exit plan (`escape`, "
             "the motion out of the sets soonest that does not drive toward the person in the next 0.5 s) or the "
             "braking plan (`infeasible`) when braking ranks first.",
             (f"- The colliding person was predicted at that replan in {predicted} of {n} collisions, and the contact "
             f"point lay inside that prediction in {inside} of {n}. A contact inside the prediction is not a miss of "
             "the prediction: the robot was caught by a predicted set it could not leave in time (the recorded "
             "people walk up to 1.5 m/s, the robot drives at most 1 m/s, and the people replay their tracks "
             "without reacting to it)."),
             (f"- {unseen} of the {n} colliding people had been in view (present and within the sensing range) for "
             f"less than {UNSEEN:g} s at the contact ({unseen_moving} of them with the robot moving): they appeared "
             "next to the robot, where the recording starts to annotate them, and no plan could have reacted."),
             "- Collisions per window: " + ", ".join(f"{w} {k}" for w, k in Counter(r["scenario"] for r, _ in
                                                                                 contacts).most_common()) + ".",
             (f"- {n_t} episodes ran out of time without contact, {spline_t} of them with the spline planner "
             f"({per_planner.get('spline', 0)} spline episodes in all)."),
             ]
    return "\n".join(lines)
