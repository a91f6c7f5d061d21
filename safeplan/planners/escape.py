"""The exit plan: when the robot disk already overlaps people's predicted sets at t0, the motion that gets it out
of the sets soonest, instead of braking where the person is predicted to be (`EvasiveFallback.exit_plan`).

When the robot disk already overlaps one or more people's sets at t0 (the "overlapped" sets), no plan is
collision-free, and braking leaves the robot standing where the person is predicted to be. The evasive plan's
candidates (`EvasiveFallback.candidates`) are then judged by how soon they get the disk out of the predicted
sets:
- hard rejection: a candidate whose disk ever overlaps a static obstacle or a set at t0 of a person who is NOT
  overlapped (taken as standing for the whole horizon) is dropped, by the lower bound of the exact check
  (`screen`), so a kept candidate provably never enters them; braking is never rejected;
- exit time: the clearance c_k = min over every person's set at its time (`set_at`) and the static obstacles of
  the signed distance from the disk, sampled at the plan times t_k; the exit time is the first t_k after which
  c_j >= 0 for every j >= k (inf when the disk is inside a set at the horizon's end);
- passive safety: the overlapped person is most likely near the centroid of their set (the set at t0 is the
  disk around the measured position; later sets follow the predicted motion). A candidate that, at a plan time
  within `imminent` seconds, is moving (faster than `at_rest` m/s over the step ending then) and has its
  centre closer to that centroid at that time than the robot's centre is now to the centroid now, drives
  toward where the person probably is while it can still touch them; it ranks after every candidate that does
  not (in particular after braking from rest);
- choice, lexicographic: passive safety as above; the earliest exit time; then the least time inside the sets
  (the plan steps with c_k < 0); then the largest clearance after the exit (min c_j from the exit on, capped at
  `enough`; for a candidate that never gets out, c at the horizon's end, i.e. the shallowest final depth);
  ties go to braking, then to the candidate ending nearest the goal.
Driving directly away from the overlapped person's set (a "turn away" candidate, away from the nearest point of
the set, or from its centroid when the centre is inside it) is usually the winner; braking wins when the set
moves off the robot at least as soon. The exit time ranks on samples; the plan's message also gives the exact
clearance (`plan.check_trajectory`) of the chosen motion from its exit time to the horizon's end. The result has
status `PlanStatus.ESCAPE` (never ok; `collision_free` is False since it starts inside a set), or the braking
plan with status infeasible when braking wins.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import shapely

from ..plan import Plan, PlanStatus, Problem, braking_plan, build_plan, check_trajectory, overlapped_humans, set_at
from ..robot import DubinsCar, rollout_unchecked


def sampled_clearance(robot: DubinsCar, problem: Problem, times, positions) -> np.ndarray:
    """Signed clearance (m) of each candidate's disk at each plan time (C, N+1): the smallest over every
    person's set at that time (`set_at`) and the static obstacles of the distance from the centre minus the
    radius, the centre's depth inside a set counted negative. positions (C, N+1, 2) at the plan times (N+1,)
    s. Samples only (the exit ranking); proves nothing between them."""
    times = np.asarray(times, dtype=float)
    n_c, n_t = positions.shape[:2]
    pts = shapely.points(positions.reshape(-1, 2))

    def signed(geom):
        d = shapely.distance(geom, pts)
        inside = d <= 0
        if np.any(inside):
            d = d.copy()
            d[inside] = -shapely.distance(geom.boundary, pts[inside])
        return d.reshape(n_c, n_t)

    out = np.full((n_c, n_t), np.inf)
    if not problem.obstacle_union.is_empty:
        out = signed(problem.obstacle_union)
    pts_k = pts.reshape(n_c, n_t)
    for occ in problem.humans:
        for k in range(n_t):
            g = set_at(occ, float(times[k]))
            if g.is_empty:
                continue
            d = shapely.distance(g, pts_k[:, k])
            inside = d <= 0
            if np.any(inside):
                d[inside] = -shapely.distance(g.boundary, pts_k[inside, k])
            out[:, k] = np.minimum(out[:, k], d)
    return out - robot.radius


def exit_measures(times, clearance, enough: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(exit time (s after t0, inf if never out), time inside (s), clearance after the exit (m), capped at
    `enough`) of each candidate (C,), from the sampled clearance (C, N+1) at the plan times (N+1,) (module
    docstring)."""
    times = np.asarray(times, dtype=float)
    out = clearance >= 0
    # tail_out[c, k]: out at every sample from k on
    tail_out = np.flip(np.logical_and.accumulate(np.flip(out, axis=1), axis=1), axis=1)
    exited = tail_out[:, -1]
    first = np.where(exited, np.argmax(tail_out, axis=1), len(times) - 1)
    exit_time = np.where(exited, times[first] - times[0], np.inf)
    inside = np.sum(~out[:, 1:], axis=1) * float(times[1] - times[0])
    tail_min = np.flip(np.minimum.accumulate(np.flip(clearance, axis=1), axis=1), axis=1)
    after = np.where(exited, tail_min[np.arange(len(first)), first], clearance[:, -1])
    return exit_time, inside, np.minimum(after, enough)


def closing_in(problem: Problem, times, positions, controls, overlapped, imminent: float,
               at_rest: float) -> np.ndarray:
    """Whether each candidate drives toward an overlapped person (C,) bool (module docstring, passive safety).

    positions (C, N+1, 2) and controls (C, N, 2) at the plan times (N+1,) s; overlapped: the occupancies whose
    set at t0 the robot disk overlaps. True when at some plan time t_k <= t0 + `imminent` (k >= 1) the
    candidate moves faster than `at_rest` over the step ending at t_k and its centre is closer to the
    centroid of that person's set at t_k than the start is to the centroid of the set at t0.
    """
    times = np.asarray(times, dtype=float)
    ks = [k for k in range(1, len(times)) if times[k] - times[0] <= imminent + 1e-9]
    out = np.zeros(len(positions), dtype=bool)
    if not ks:
        return out
    moving = controls[:, [k - 1 for k in ks], 0] > at_rest
    for occ in overlapped:
        g0 = set_at(occ, float(times[0]))
        c0 = np.asarray(g0.centroid.coords[0])
        d0 = math.hypot(*(problem.state[:2] - c0))
        ck = np.array([set_at(occ, float(times[k])).centroid.coords[0] for k in ks])
        d = np.hypot(*(positions[:, ks] - ck[None]).transpose(2, 0, 1))
        out |= np.any(moving & (d < d0 - 1e-9), axis=1)
    return out


def exit_plan(fallback, problem: Problem, times, reason: str, started: float, iterations: int = 0,
              planner: str = "", diagnostics: dict | None = None) -> Plan:
    """The exit plan (module docstring) for a problem whose start overlaps people's sets at t0 (and no static
    obstacle), over the plan times (N+1,) s.

    Parameters
    ----------
    fallback : safeplan.planners.evasive.EvasiveFallback
        Gives the candidates, the screen, the robot and the parameters (enough, imminent, at_rest, spacing).
    problem : safeplan.plan.Problem
        The validated query; the robot disk at problem.state overlaps at least one person's set at t0.
    times : array_like of float, shape (N+1,)
        The plan times (s), times[0] = problem.t0.
    reason : str
        Why no collision-free plan exists (starts the message).
    started : float
        perf_counter() at the start of the planning call (for solve_time).
    iterations : int, optional
        Planner iterations spent so far.
    planner : str, optional
        The planner's name.
    diagnostics : dict, optional
        Carried into the plan's diagnostics, with "exit" added (overlapped people, choice, exit times).

    Returns
    -------
    Plan
        Status `escape` with the chosen motion, or the braking plan with status `infeasible` when braking
        ranks first (or every other candidate is rejected). Never collision-free.
    """
    times = np.asarray(times, dtype=float)
    inside_of = overlapped_humans(fallback.robot, problem)
    others = [occ for i, occ in enumerate(problem.humans) if i not in inside_of]
    hold = fallback._standing_problem(replace(problem, humans=tuple(others)))
    cands = [(name, fallback.robot.clip_controls(u)) for name, u in fallback.candidates(problem, times)]
    hard, _ = fallback.screen(replace(problem, humans=()), hold, times, np.stack([u for _, u in cands]))
    kept = [0] + [i for i in range(1, len(cands)) if hard[i] >= 0]
    poses = np.stack([rollout_unchecked(problem.state[:3], cands[i][1], np.diff(times))[:, :2] for i in kept])
    exit_time, inside, after = exit_measures(times, sampled_clearance(fallback.robot, problem, times, poses),
                                              fallback.enough)
    goal_gap = np.hypot(*(poses[:, -1] - problem.goal).T)
    closing = closing_in(problem, times, poses, np.stack([cands[i][1] for i in kept]),
                         [problem.humans[i] for i in inside_of], fallback.imminent, fallback.at_rest)
    keys = [(bool(closing[j]), exit_time[j], round(inside[j], 6), -round(after[j], 3), kept[j] != 0, goal_gap[j])
            for j in range(len(kept))]
    best = min(range(len(kept)), key=lambda j: keys[j])
    choice = kept[best]
    who = ", ".join(f"human {i}" for i in inside_of)

    def when(t):
        return "never within the horizon" if math.isinf(t) else f"at t0 + {t:.1f} s"

    diag = dict(diagnostics or {})
    diag["exit"] = {"overlapped": list(inside_of), "candidates": len(cands), "rejected": len(cands) - len(kept),
                    "choice": cands[choice][0], "exit_time": float(exit_time[best]),
                    "braking_exit_time": float(exit_time[0]), "time_inside": float(inside[best]),
                    "closing_in": [cands[kept[j]][0] for j in range(len(kept)) if closing[j]]}
    brake_note = f"braking gets out {when(exit_time[0])}"
    if choice == 0:
        tail = ("every exit motion enters a static obstacle or another person's set at t0" if len(kept) == 1
                else "no exit motion gets out of the sets sooner than braking without driving toward the "
                     "overlapped person")
        return braking_plan(fallback.robot, problem, times, fallback.brake_decel,
                            f"{reason}; {tail} ({brake_note})", started, iterations, planner,
                            status=PlanStatus.INFEASIBLE, diagnostics=diag)
    plan = build_plan(fallback.robot, problem, times, cands[choice][1], PlanStatus.ESCAPE, "", started, iterations,
                      planner, diag, spacing=fallback.spacing)
    verdict = ""
    if math.isfinite(exit_time[best]):
        k = round(exit_time[best] / float(times[1] - times[0]))
        if k < len(times) - 1:
            rest = replace(problem, state=plan.states[k], t0=float(times[k]))
            c = check_trajectory(fallback.robot, rest, times[k:], plan.controls[k:],
                                 spacing=fallback.spacing).clearance
            diag["exit"]["exact_clearance_after_exit"] = c
            verdict = f", exact clearance from then on {c:.3f} m"
    msg = (f"{reason}; exit plan '{cands[choice][0]}' out of the sets of {who} (and every other set) "
           f"{when(exit_time[best])} ({inside[best]:.1f} s inside){verdict}; it never enters a static obstacle "
           f"or another person's set at t0; NOT collision-free ({brake_note})")
    return replace(plan, message=msg)
