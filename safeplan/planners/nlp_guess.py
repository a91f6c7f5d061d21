"""Initial guesses and warm starts of `NLPPlanner`: where each attempt's IPOPT solve starts.

`InitialGuesses` is a mixin of `NLPPlanner` (it reads the planner's basis, robot, horizon and warm-start state):

- warm: the previous solution shifted by the elapsed time, its tail extended at constant velocity, re-anchored
  at the new start, with the previous multipliers shifted alike (`_shifted_duals`);
- cold: the least-colliding of 15 Dubins-feasible guesses (`_best_cold_guess`, scored on the distance grids);
- cold_slow: a crawl along the heading (the guess for waiting).

Every guess has nonzero speed (the flat-output map is singular at zero speed).
"""
from __future__ import annotations

import math

import numpy as np

from ..plan import Problem


class InitialGuesses:
    """The initial-guess methods of `NLPPlanner` (a mixin; see the module docstring)."""

    def _guess_positions(self, problem: Problem, name: str, target, ctx) -> np.ndarray:
        """Initial-guess sample positions (N+1, 2) for attempt `name`; never at zero speed."""
        ts = self.sample_times
        x0, th = problem.state[:2], problem.state[2]
        v_min = 0.1 * self.robot.v_max
        if name == "warm":
            shift = problem.t0 - self._warm["t0"]
            tau = ts + shift
            inside = tau <= self.horizon
            old = self._warm["points"]
            pos = np.empty((len(ts), 2))
            pos[inside] = self.basis.basis(tau[inside]) @ old
            end = self.basis.basis([self.horizon]) @ old
            end_v = self.basis.basis([self.horizon], 1) @ old
            pos[~inside] = end + end_v * (tau[~inside] - self.horizon)[:, None]
            pos += (x0 - pos[0])[None]  # re-anchor at the actual start
            speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) / self.dt
            if speed.min() < v_min:
                pos += v_min * ts[:, None] * np.array([math.cos(th), math.sin(th)])[None]
            return pos
        if name == "cold_slow":  # creep along the heading: the guess for waiting
            return x0 + v_min * ts[:, None] * np.array([math.cos(th), math.sin(th)])[None]
        return self._best_cold_guess(problem, target, ctx)

    def _pursuit(self, x0, heading: float, via, target, speed: float) -> np.ndarray:
        """Sample positions (N+1, 2) of the car driving at `speed` m/s toward `via` (until within 0.3 m), then toward
        `target`, turning at most 0.8 omega_max: a Dubins-feasible curve, never at zero speed."""
        v_min = 0.1 * self.robot.v_max
        pos = np.empty((self.n_steps + 1, 2))
        x, y = float(x0[0]), float(x0[1])
        aim = via if via is not None else target
        w_max = 0.8 * self.robot.omega_max
        for k in range(self.n_steps + 1):
            pos[k] = x, y
            if via is not None and math.hypot(aim[0] - x, aim[1] - y) < 0.3:
                aim = target
            bearing = math.atan2(aim[1] - y, aim[0] - x)
            turn = min(max(math.remainder(bearing - heading, 2 * math.pi) / self.dt, -w_max), w_max)
            remaining = math.hypot(target[0] - x, target[1] - y)
            v = max(v_min, min(speed, remaining / self.dt))
            heading += turn * self.dt
            x += v * self.dt * math.cos(heading)
            y += v * self.dt * math.sin(heading)
        return pos

    def _best_cold_guess(self, problem: Problem, target, ctx) -> np.ndarray:
        """The least-colliding of a few Dubins-feasible guesses: straight for the target, or around a via point
        0.6 or 1.2 m to either side of the way there, at 0.8, 0.4 and 0.15 v_max; ties go to the one ending
        nearest the target. Scored on the distance grids (cheap), so IPOPT starts outside the sets if it can."""
        x0, th = problem.state[:2], problem.state[2]
        to = np.asarray(target, dtype=float) - x0
        dist = float(np.hypot(*to))
        ahead = to / dist if dist > 1e-9 else np.array([math.cos(th), math.sin(th)])
        side = np.array([-ahead[1], ahead[0]])
        mid = x0 + ahead * min(dist, self.robot.v_max * self.horizon) / 2
        vias = [None] + [mid + off * side for off in (-1.2, -0.6, 0.6, 1.2)]
        guesses = [self._pursuit(x0, th, via, target, f * self.robot.v_max) for via in vias
                   for f in (0.8, 0.4, 0.15)]
        pos = np.stack(guesses)  # (G, N+1, 2)
        short_h = np.maximum(ctx["margin_h"] - ctx["humans"].lookup(pos[:, 1:]), 0).sum(axis=1)
        short_o = np.maximum(ctx["margin_o"] - ctx["obstacles"].lookup(pos[:, 1:].reshape(-1, 1, 2))[:, 0]
                             .reshape(len(guesses), -1), 0).sum(axis=1)
        end = np.hypot(*(pos[:, -1] - target).T)
        best = int(np.lexsort((end, np.round(short_h + short_o, 3)))[0])
        return guesses[best]

    def _limit_speed(self, points: np.ndarray, cap: float) -> np.ndarray:
        """Control points (n, 2) whose derivative control points are at most `cap` m/s (a guess repair: each
        too-long control-polygon leg is shortened and every later point moved with it)."""
        pts = points.copy()
        scale = np.abs(self._deriv[np.arange(len(pts) - 1), np.arange(1, len(pts))])  # 3 / knot span per leg
        for i in range(1, len(pts) - 1):
            leg = pts[i + 1] - pts[i]
            speed = scale[i] * float(np.hypot(*leg))
            if speed > cap:
                pts[i + 1:] += (leg * (cap / speed) - leg)[None]
        return pts

    def _shifted_duals(self, shift: float) -> tuple[np.ndarray, np.ndarray]:
        """The previous multipliers moved `shift` seconds ahead: per-sample rows by whole samples (the tail
        repeats the last sample), per-control-point rows by whole knot intervals."""
        lam_g, lam_x = self._warm["lam_g"].copy(), self._warm["lam_x"].copy()
        m = round(float(shift) / self.dt)
        knot = self.basis.knots[4] - self.basis.knots[3]
        mc = round(float(shift) / float(knot))

        def shift_block(v, by):
            if by <= 0 or len(v) == 0:
                return v
            by = min(by, len(v) - 1)
            return np.concatenate([v[by:], np.repeat(v[-1:], by)])

        for name, sl in self._rows.items():
            lam_g[sl] = shift_block(lam_g[sl], mc if name == "speed" else (0 if name == "turn0" else m))
        n_free, N = self._n_free, self.n_steps
        lam_x[n_free:n_free + N] = shift_block(lam_x[n_free:n_free + N], m)
        lam_x[n_free + N:] = shift_block(lam_x[n_free + N:], m)
        return lam_g, lam_x

