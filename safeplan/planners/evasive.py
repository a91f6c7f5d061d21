"""`EvasiveFallback`: when no verified plan toward the goal exists, the simple motion that keeps farthest from
the predicted sets over the whole horizon, instead of braking where the robot stands.

Candidates (piecewise-constant Dubins controls over the plan times, `EvasiveFallback.candidates`):
- wait: the braking plan (brake at `brake_decel` along the heading, then stand);
- arcs: hold (v, omega) over the whole horizon for v in `speeds` x v_max and omega in `turn_rates` x omega_max
  (straight ahead and arcs to either side, at several speeds);
- turn then drive: turn by each of `turn_angles` (left and right) and by the angle that points directly away
  from each of the nearest people's sets now, braking while turning and then on the spot
  (`turning.turn_controls`; a car with v >= 0 cannot reverse), then drive straight at `speeds` x v_max;
- swerve (`swerve`, default on): the same turns taken while driving at `speeds` x v_max (an arc at up to
  omega_max, `swerve_controls`), then straight on: a sideways step out of a walker's lane that starts at once,
  where turning on the spot first leaves the robot standing in the lane for up to 2.9 s (pi at 1.1 rad/s).

Hard rejection: a candidate whose disk ever overlaps a static obstacle, or a set that holds at the start (each
person's set at t0, taken as standing for the whole horizon), is dropped. The test is the exact check
(`plan.check_trajectory`) against the union of those sets, so a kept candidate provably never enters them.

Braking, the plan returned without this fallback, is the baseline: it is always a candidate (never
rejected), so a safe braking plan is never replaced by an unsafe motion, nor by one with less clearance than
braking's clearance capped at `enough`, except by a progress-making one that keeps `progress_clearance`.

Choice: among the candidates that are collision-free over the horizon (exact check of the real problem), those
that make progress come first (`prefer_progress`, default on): a candidate whose clearance is at least
`progress_clearance` m (0.2 m, at most `enough`) and that ends at least `min_progress` m (0.1 m) nearer the goal
than braking does; among them the one ending nearest the goal (to 10 cm), then the larger clearance. The
fallback runs when the planner found no verified plan toward the goal, often because the optimiser or the
sampled curves got stuck behind a set although a simple motion toward the goal keeps clear of every predicted
set over the horizon: such a motion is verified exactly as a planner's plan is, while the motion that keeps
the most clearance usually leads away from the goal. Without such a candidate (or with `prefer_progress` off),
the largest minimum clearance to the predicted sets at their times, capped at `enough` metres; ties (every
candidate at or beyond the cap, or the same clearance to 1 mm) go to braking, then to the one ending nearest
the goal. When no candidate is collision-free: first, passive safety for an imminent contact: a candidate that
meets a predicted set within `imminent` seconds (the closed loop's replan period by default: a contact that
soon cannot be undone by the next replan) while still moving (faster than `at_rest` m/s over the step of the
contact) ranks after every candidate that does not (one at rest when the set reaches it, or meeting it later),
so that if a contact comes, the robot is not the one driving into it; then the one that keeps farthest from where
the people most likely are (`likely_gaps`: the smallest distance over the horizon from the robot centre to the
centroid of each person's set at the same time, capped at `likely_enough` m and compared to 1 cm); then the one
that meets a predicted set latest (sampled at the plan times, `contact_times`), then the largest clearance. A
predicted set that blocks every motion is much wider than the person in it: "latest" alone lets the robot drive
across the person's likely path (e.g. sideways into the lane of a person walking at it) because the far edge of
the set is met a little later; the distance to the centroids ranks that motion after the ones that stay clear of
the lane. A negative clearance only
measures how deep the disk goes into a set, and "least deep" alone favours driving head-on through a growing
set to its thin far side; "latest" keeps the robot out of the sets for as long as possible and leaves the most
time to the next replan.
Every candidate is screened at a coarse spacing (`screen_spacing`, still a lower bound on the clearance), and
the best `n_refined` of them and braking are checked again at the planners' spacing.

The result is the braking plan itself (status braking / infeasible, as without this fallback) when braking
wins or every candidate is rejected, and otherwise a plan of status `PlanStatus.EVASIVE` whose
`collision_free` says whether it is verified safe over the horizon.

Exit mode (`EvasiveFallback.exit_plan`, `planners.escape`): when the robot already overlaps a person's set at
t0, the same candidates ranked by how soon they get the robot out of the predicted sets.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..plan import (Plan, PlanStatus, Problem, _signed_window_distance, braking_controls, braking_plan, build_plan,
                    check_trajectory, set_at)
from ..robot import DubinsCar, _positive_finite, rollout_unchecked, states_along, wrap_angle
from .turning import turn_controls


def swerve_controls(robot: DubinsCar, speed: float, turn: float, dt: float, n: int) -> np.ndarray:
    """Controls (n, 2) that turn by `turn` rad while driving at `speed` m/s, then drive straight on.

    The turn takes k = ceil(|turn| / (omega_max dt)) whole steps of dt seconds at the constant rate
    turn / (k dt) (an arc of radius speed k dt / |turn|), the rest of the n steps hold (speed, 0): the robot
    steps aside at once instead of stopping to turn on the spot (`turning.turn_controls`).
    """
    k = min(n, math.ceil(abs(turn) / (robot.omega_max * dt) - 1e-9))
    u = np.tile([float(speed), 0.0], (n, 1))
    if k > 0:
        u[:k, 1] = turn / (k * dt)
    return u


class EvasiveFallback:
    """The evasive plan of the module docstring, for `robot` (a DubinsCar) braking at `brake_decel` m/s^2.

    speeds: fractions of v_max to drive at; turn_rates: fractions of omega_max for the arcs; turn_angles: turns
    (rad, both signs are used) before driving straight; n_away: how many of the nearest people give a "turn
    directly away" candidate; enough: clearance (m) beyond which no candidate is preferred over another;
    screen_spacing, spacing: path spacing (m) of the screening and of the final exact check; n_refined: how
    many of the best screened candidates get the final check; imminent (s), at_rest (m/s): a contact sooner
    than `imminent` with the robot faster than `at_rest` is ranked last among unsafe candidates (passive safety,
    module docstring); likely_enough (m): the distance from the people's likely positions (their sets' centroids)
    beyond which unsafe candidates are not told apart by it (module docstring); swerve: add the candidates that
    turn while driving (module docstring); prefer_progress, min_progress (m), progress_clearance (m): the
    collision-free candidates keeping at least `progress_clearance` (at most `enough`) and ending at least
    `min_progress` m nearer the goal than braking come first, nearest the goal first (module docstring).
    """

    def __init__(self, robot: DubinsCar, brake_decel: float = 1.0, speeds=(0.5, 1.0),
                 turn_rates=(-1.0, -0.5, 0.0, 0.5, 1.0), turn_angles=(0.25 * math.pi, 0.5 * math.pi,
                                                                      0.75 * math.pi, math.pi),
                 n_away: int = 3, enough: float = 0.5, screen_spacing: float = 0.1, spacing: float = 0.02,
                 n_refined: int = 3, imminent: float = 0.5, at_rest: float = 0.05, likely_enough: float = 1.0,
                 swerve: bool = True, prefer_progress: bool = True, min_progress: float = 0.1,
                 progress_clearance: float = 0.2):
        self.robot = robot
        self.prefer_progress = bool(prefer_progress)
        self.min_progress = _positive_finite("min_progress", min_progress, allow_zero=True)
        self.progress_clearance = _positive_finite("progress_clearance", progress_clearance, allow_zero=True)
        self.swerve = bool(swerve)
        self.brake_decel = float(brake_decel)
        self.speeds = tuple(float(np.clip(s, 0.0, 1.0)) for s in speeds)
        self.turn_rates = tuple(float(np.clip(w, -1.0, 1.0)) for w in turn_rates)
        self.turn_angles = tuple(float(a) for a in turn_angles)
        self.n_away = int(n_away)
        self.enough = _positive_finite("enough", enough, allow_zero=True)
        self.screen_spacing = _positive_finite("screen_spacing", screen_spacing)
        self.spacing = _positive_finite("spacing", spacing)
        self.n_refined = max(1, int(n_refined))
        self.imminent = _positive_finite("imminent", imminent, allow_zero=True)
        self.at_rest = _positive_finite("at_rest", at_rest, allow_zero=True)
        self.likely_enough = _positive_finite("likely_enough", likely_enough, allow_zero=True)

    # -- candidates ---------------------------------------------------------------------------------------
    def _away_turns(self, problem: Problem) -> list:
        """Turns (rad) that point the heading directly away from each of the `n_away` nearest sets at t0."""
        p = shapely.points(problem.state[:2])
        found = []
        for occ in problem.humans:
            g = set_at(occ, problem.t0)
            if g.is_empty:
                continue
            near = shapely.get_coordinates(shapely.shortest_line(g, p))[0]
            away = problem.state[:2] - near
            if math.hypot(*away) < 1e-9:
                away = problem.state[:2] - np.array(g.centroid.coords[0])
            if math.hypot(*away) < 1e-9:
                continue
            found.append((float(shapely.distance(g, p)),
                          float(wrap_angle(math.atan2(away[1], away[0]) - problem.state[2]))))
        return [turn for _, turn in sorted(found)[:self.n_away]]

    def candidates(self, problem: Problem, times) -> list:
        """The candidate motions [(name, controls (N, 2))] for the plan times (N+1,) s; the first is braking."""
        times = np.asarray(times, dtype=float)
        n, dt = len(times) - 1, float(times[1] - times[0])
        v0, r = float(problem.state[3]), self.robot
        out = [("wait (brake)", braking_controls(v0, times, self.brake_decel))]
        for f in self.speeds:
            for w in self.turn_rates:
                out.append((f"arc v={f * r.v_max:.2f} omega={w * r.omega_max:+.2f}",
                            np.tile([f * r.v_max, w * r.omega_max], (n, 1))))
        turns = [s * a for a in self.turn_angles for s in (1.0, -1.0) if not (s < 0 and abs(a - math.pi) < 1e-9)]
        labelled = [(t, f"turn {math.degrees(t):+.0f} deg") for t in turns] + \
                   [(t, f"turn away {math.degrees(t):+.0f} deg") for t in self._away_turns(problem)]
        for turn, label in labelled:
            prefix = turn_controls(r, v0, turn, dt, self.brake_decel)[:n]
            for f in self.speeds:
                drive = np.tile([f * r.v_max, 0.0], (n - len(prefix), 1))
                out.append((f"{label}, then v={f * r.v_max:.2f}", np.vstack([prefix, drive])))
        if self.swerve:
            for turn, label in labelled:
                for f in self.speeds:
                    out.append((f"swerve: {label} at v={f * r.v_max:.2f}, then straight",
                                swerve_controls(r, f * r.v_max, turn, dt, n)))
        return out

    @staticmethod
    def sets_over(problem: Problem, times) -> list:
        """Every person's predicted set at each plan time: a list (N+1) of lists (one shapely geometry per person
        whose set is not empty then, `set_at`), built once per evasive replan for `contact_times` and
        `likely_gaps`.

        Parameters
        ----------
        problem : safeplan.plan.Problem
            The query; its humans' occupancies give the sets.
        times : array_like of float, shape (N+1,)
            The plan times (s).

        Returns
        -------
        list of list of shapely.geometry.base.BaseGeometry
            Entry k holds the non-empty sets at times[k] (m).
        """
        out = []
        for t in np.asarray(times, dtype=float):
            now = [set_at(occ, float(t)) for occ in problem.humans]
            out.append([g for g in now if not g.is_empty])
        return out

    def contact_times(self, problem: Problem, times, positions, sets=None) -> np.ndarray:
        """Seconds after t0 at which each candidate's disk first meets a predicted set (C,), inf if never.

        positions (C, N+1, 2): the candidates' centres at the plan times (N+1,); sampled at those times
        against each person's set then (`sets`: `sets_over(problem, times)`, built here when None), so this
        ranks candidates and proves nothing.
        """
        times = np.asarray(times, dtype=float)
        sets = self.sets_over(problem, times) if sets is None else sets
        first = np.full(len(positions), np.inf)
        for k in range(len(times)):
            for g in sets[k]:
                hit = shapely.distance(g, shapely.points(positions[:, k])) < self.robot.radius
                first = np.where(hit & (first > times[k] - times[0]), times[k] - times[0], first)
        return first

    def likely_gaps(self, problem: Problem, times, positions, sets=None) -> np.ndarray:
        """The smallest distance over the plan times from each candidate's centre to the centroid of any
        person's set at that time (`set_at`), where the person most likely is. Ranks candidates; proves nothing.

        Parameters
        ----------
        problem : safeplan.plan.Problem
            The query; its humans' occupancies give the sets.
        times : array_like of float, shape (N+1,)
            The plan times (s).
        positions : numpy.ndarray of float, shape (C, N+1, 2)
            The candidates' centres (m) at the plan times.
        sets : list or None, optional
            The sets at the plan times, `sets_over(problem, times)`; None builds them.

        Returns
        -------
        numpy.ndarray of float, shape (C,)
            The distances (m); inf without people.
        """
        times = np.asarray(times, dtype=float)
        sets = self.sets_over(problem, times) if sets is None else sets
        gap = np.full(len(positions), np.inf)
        for k in range(len(times)):
            for g in sets[k]:
                c = np.asarray(g.centroid.coords[0])
                gap = np.minimum(gap, np.hypot(*(positions[:, k] - c).T))
        return gap

    # -- the choice -----------------------------------------------------------------------------------------
    def _standing_problem(self, problem: Problem) -> Problem:
        """The problem whose only obstacles are the static ones and every person's set at t0 (no people)."""
        now = [set_at(occ, problem.t0) for occ in problem.humans]
        parts = [g for g in now if not g.is_empty]
        if not problem.obstacle_union.is_empty:
            parts.append(problem.obstacle_union)
        union = shapely.union_all(parts) if parts else Polygon()
        return replace(problem, obstacle_union=union, humans=())

    def screen(self, problem: Problem, standing: Problem, times, controls) -> tuple[np.ndarray, np.ndarray]:
        """Lower bounds (m) on each candidate's clearance to the standing sets (C,) and over the horizon (C,).

        controls (C, N, 2) over the plan times (N+1,). The bound of `plan.check_trajectory` (chord distance
        minus sagitta minus radius, the union of the two neighbouring sets of each occupancy interval), for
        all candidates at once on common windows of at most `screen_spacing` m of path at v_max.
        """
        r, times = self.robot, np.asarray(times, dtype=float)
        n_c, n = controls.shape[:2]
        steps = np.diff(times)
        pieces = max(1, int(math.ceil(r.v_max * float(steps.max()) / self.screen_spacing)))
        frac = np.arange(pieces) / pieces
        dense = np.concatenate([(times[:-1, None] + frac[None, :] * steps[:, None]).ravel(), times[-1:]])
        extra = [h.times[(h.times > times[0]) & (h.times < times[-1])] for h in problem.humans]
        dense = np.unique(np.concatenate([dense] + extra))
        k = np.clip(np.searchsorted(times, dense, side="right") - 1, 0, n - 1)
        pose = np.stack([states_along(problem.state[:3], u, steps, dense - times[k], k)[:, :2] for u in controls])
        a, b = pose[:, :-1], pose[:, 1:]
        wk, dur = k[:-1], np.diff(dense)
        arc = controls[:, wk, 0] * dur
        turn = np.abs(controls[:, wk, 1] * dur)
        margin = r.radius + np.where(turn > 1e-12, arc * 2 * np.sin(turn / 4) ** 2 / np.maximum(turn, 1e-12), 0.0)
        n_w = a.shape[1]
        chords = shapely.linestrings(np.stack([a, b], axis=2).reshape(-1, 2, 2)).reshape(n_c, n_w)
        mids = shapely.points(((a + b) / 2).reshape(-1, 2)).reshape(n_c, n_w)

        def signed(geom, sel=slice(None)):
            c, m = chords[:, sel], mids[:, sel]
            return _signed_window_distance(geom, c.ravel(), m.ravel()).reshape(c.shape)

        hard = np.full(n_c, np.inf)
        if not standing.obstacle_union.is_empty:
            hard = np.min(signed(standing.obstacle_union) - margin, axis=1)
        dist = np.full((n_c, n_w), np.inf)
        if not problem.obstacle_union.is_empty:
            dist = signed(problem.obstacle_union)
        mid_t = (dense[:-1] + dense[1:]) / 2
        for occ in problem.humans:  # as in check_trajectory: window j lies in one output interval `key`
            key = np.where(mid_t <= occ.t_start, 0,
                           np.where(mid_t >= occ.t_end, len(occ.times), np.searchsorted(occ.times, mid_t)))
            for group in np.unique(key):
                sel = np.flatnonzero(key == group)
                for j in {min(max(int(group) - 1, 0), len(occ.times) - 1), min(int(group), len(occ.times) - 1)}:
                    if not occ.sets[j].is_empty:
                        dist[:, sel] = np.minimum(dist[:, sel], signed(occ.sets[j], sel))
        return hard, np.min(dist - margin, axis=1)

    def _score(self, problem: Problem, standing: Problem, times, controls, spacing: float):
        """(hard clearance to the standing sets, clearance over the horizon), metres, at `spacing`."""
        hard = check_trajectory(self.robot, standing, times, controls, spacing=spacing).clearance
        if hard < 0:
            return hard, -math.inf
        return hard, check_trajectory(self.robot, problem, times, controls, spacing=spacing).clearance

    def plan(self, problem: Problem, times, reason: str, started: float, iterations: int = 0, planner: str = "",
             diagnostics: dict | None = None) -> Plan:
        """The evasive plan (module docstring) for `problem` over the plan times (N+1,) s; `reason` says why no
        planner attempt passed and starts the message; started: perf_counter() at the start of the call."""
        times = np.asarray(times, dtype=float)
        cands = [(name, self.robot.clip_controls(u)) for name, u in self.candidates(problem, times)]
        standing = self._standing_problem(problem)
        hard, clear = self.screen(problem, standing, times, np.stack([u for _, u in cands]))
        screened = list(zip(hard, np.where(hard >= 0, clear, -math.inf)))
        poses = np.stack([rollout_unchecked(problem.state[:3], u, np.diff(times))[:, :2] for _, u in cands])
        goal_gap = np.hypot(*(poses[:, -1] - problem.goal).T)
        sets = self.sets_over(problem, times)
        contact = self.contact_times(problem, times, poses, sets)
        # moving into an imminent contact: the speed over the plan step that ends at the contact's sample time
        dt = float(times[1] - times[0])
        k_hit = np.clip(np.round(np.where(np.isfinite(contact), contact, 0.0) / dt).astype(int), 0, len(times) - 1)
        speed_at = np.array([float(u[k - 1, 0]) if k > 0 else float(problem.state[3])
                             for (_, u), k in zip(cands, k_hit)])
        rams = np.isfinite(contact) & (contact <= self.imminent + 1e-9) & (speed_at > self.at_rest)
        likely = np.round(np.minimum(self.likely_gaps(problem, times, poses, sets), self.likely_enough), 2)

        # progress: a collision-free candidate keeping at least progress_clearance m and ending at least
        # min_progress m nearer the goal than braking ranks before every other collision-free one, nearest the goal
        # (to 10 cm) first; the rest rank by clearance capped at `enough`, ties to braking (module docstring)
        gains = self.prefer_progress & (goal_gap <= goal_gap[0] - self.min_progress)
        progress_min = min(self.progress_clearance, self.enough)

        def rank_key(i, clearance):
            if clearance >= 0:
                capped = round(min(clearance, self.enough), 3)
                if gains[i] and clearance >= progress_min:
                    return (0, 0, round(goal_gap[i], 1), -capped, i != 0, goal_gap[i])
                return (0, 1, -capped, 0.0, i != 0, goal_gap[i])
            return (1, bool(rams[i]), -likely[i], -contact[i], -round(clearance, 3), i != 0, goal_gap[i])

        kept = [i for i, (hard, _) in enumerate(screened) if hard >= 0 and i > 0]
        best = sorted(kept, key=lambda i: rank_key(i, screened[i][1]))[:self.n_refined]
        # braking is the baseline and is never rejected: the result is never worse than braking
        refined = {0: check_trajectory(self.robot, problem, times, cands[0][1], spacing=self.spacing).clearance}
        for i in best:
            hard, clear = self._score(problem, standing, times, cands[i][1], self.spacing)
            if hard >= 0:
                refined[i] = clear
        diag = dict(diagnostics or {})
        diag["evasive"] = {"candidates": len(cands), "rejected": len(cands) - 1 - len(kept),
                           "screened_clearance": {cands[i][0]: screened[i][1] for i in kept}}
        choice = min(refined, key=lambda i: rank_key(i, refined[i]))
        brake_note = f"braking: {refined[0]:.3f} m"
        diag["evasive"].update(choice=cands[choice][0], braking_clearance=refined[0])
        if choice == 0 and len(refined) == 1:
            return braking_plan(self.robot, problem, times, self.brake_decel,
                                f"{reason}; every evasive motion enters a static obstacle or a set that holds now",
                                started, iterations, planner, diagnostics=diag)
        if choice == 0:
            return braking_plan(self.robot, problem, times, self.brake_decel,
                                f"{reason}; no evasive motion keeps more clearance than braking", started,
                                iterations, planner, diagnostics=diag)
        plan = build_plan(self.robot, problem, times, cands[choice][1], PlanStatus.EVASIVE, "", started,
                          iterations, planner, diag, spacing=self.spacing)
        verdict = ("collision-free" if plan.collision_free else
                   f"NOT collision-free (against {plan.diagnostics['worst_set']} at "
                   f"t = {plan.diagnostics['worst_time']:.2f} s)")
        msg = (f"{reason}; evasive plan '{cands[choice][0]}': minimum clearance {plan.clearance:.3f} m over the "
               f"horizon, {verdict} ({brake_note})")
        return replace(plan, message=msg)

    def exit_plan(self, problem: Problem, times, reason: str, started: float, iterations: int = 0,
                  planner: str = "", diagnostics: dict | None = None) -> Plan:
        """The exit plan of `safeplan.planners.escape.exit_plan` with this fallback's candidates and parameters:
        for a problem whose start overlaps people's sets at t0 (and no static obstacle). Parameters and result as
        there (status `escape`, or the braking plan with status `infeasible`; never collision-free)."""
        from .escape import exit_plan
        return exit_plan(self, problem, times, reason, started, iterations, planner, diagnostics)
