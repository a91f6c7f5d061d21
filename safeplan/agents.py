"""Simulated and recorded people: the humans of the closed loop, whose true behaviour the predictor may not model.

Nobody here reacts to the robot (as in a replay of recorded people), so each agent's whole path is known
once it is made: a piecewise-linear track `knots` (times, positions) that the simulator samples. Between
knots the person walks in a straight line at constant speed, which is what `position_at` returns, so the
continuous-time collision check is exact against it.

Behaviours (`BehaviourConfig.kind`):
- "goal": walks toward a goal at its speed; every `noise_dt` seconds it draws a heading
  atan2(goal - x) + N(0, heading_noise^2) (a goal the model knows, or one it does not); at the goal it stands
  (or wanders, `then = "wander"`);
- "waypoints": scripted straight lines through the waypoints at constant speed (optionally looping);
- "wander": a heading random walk (increments N(0, turn_noise^2 noise_dt) every noise_dt), turning back
  inside the world bounds and away from obstacles;
- "stand": does not move;
- "replay": a recorded track (ETH/UCY), linearly interpolated in time; the person is present only between
  its first and last recorded time (`active`).

Simulated agents stand at their start before t = 0 and are present at every time.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Point, box as shapely_box

from .errors import SafeplanError
from .scenario import HumanConfig, World

#: Time step (s) of the simulated walkers' knots.
AGENT_DT = 0.05


class Agent:
    """A person's true path: knot times (K,) s, knot positions (K, 2) m, walked linearly between knots.

    `active_from`, `active_until` (s): when the person is present (recorded people come and go).
    """

    def __init__(self, name: str, radius: float, times, positions, active_from: float = -math.inf,
                 active_until: float = math.inf, kind: str = ""):
        t = np.asarray(times, dtype=float).reshape(-1)
        p = np.asarray(positions, dtype=float).reshape(-1, 2)
        if len(t) != len(p) or len(t) < 1:
            raise SafeplanError(f"agent {name!r}: {len(t)} knot times but {len(p)} positions")
        if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(t)) or not np.all(np.isfinite(p)):
            raise SafeplanError(f"agent {name!r}: knot times must be finite and strictly increasing")
        self.name, self.radius, self.kind = name, float(radius), kind
        self.times, self.positions = t, p
        self.active_from, self.active_until = float(active_from), float(active_until)

    def position_at(self, t) -> np.ndarray:
        """True positions (T, 2) (or (2,) for a scalar t), linear between knots, held beyond the ends."""
        tt = np.asarray(t, dtype=float)
        out = np.stack([np.interp(tt.reshape(-1), self.times, self.positions[:, k]) for k in range(2)], axis=-1)
        return out[0] if tt.ndim == 0 else out

    def active(self, t) -> np.ndarray:
        """Whether the person is present at time(s) t."""
        tt = np.asarray(t, dtype=float)
        return (tt >= self.active_from - 1e-9) & (tt <= self.active_until + 1e-9)

    def velocity_at(self, t: float) -> np.ndarray:
        """The velocity (m/s) over the knot interval containing t (zero outside the track)."""
        i = int(np.searchsorted(self.times, t, side="right") - 1)
        if i < 0 or i >= len(self.times) - 1:
            return np.zeros(2)
        return (self.positions[i + 1] - self.positions[i]) / (self.times[i + 1] - self.times[i])

    def __repr__(self):
        return f"Agent({self.name!r}, {self.kind}, {len(self.times)} knots in [{self.times[0]:g}, {self.times[-1]:g}] s)"


def _free_region(world: World, radius: float):
    """Where a walker's centre may go: inside the bounds shrunk by its radius, outside obstacles grown by it."""
    xmin, ymin, xmax, ymax = world.bounds
    inner = shapely_box(xmin + radius, ymin + radius, xmax - radius, ymax - radius)
    obstacles = [o.geometry.buffer(radius) for o in world.obstacles]
    return inner, (shapely.union_all(obstacles) if obstacles else None)


def _walk_goal(start, goal, speed, noise, noise_dt, t_end, rng, dt=AGENT_DT):
    """Knots of a walker heading for `goal` with heading noise; returns (times, positions, t_arrival or None)."""
    x = np.array(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    times, pos = [0.0], [x.copy()]
    t, next_draw, offset = 0.0, 0.0, 0.0
    n = int(math.ceil(t_end / dt))
    for k in range(n):
        d = g - x
        dist = float(np.hypot(*d))
        if dist <= 1e-9:
            return np.array(times), np.array(pos), t
        if t >= next_draw - 1e-12:
            offset = noise * rng.standard_normal() if noise > 0 else 0.0
            next_draw += noise_dt
        h = math.atan2(d[1], d[0]) + offset
        step = speed * dt
        if dist <= step:
            # arrive exactly at the goal this step (at the time that takes)
            t_arr = t + dist / speed
            times.append(t_arr)
            pos.append(g.copy())
            return np.array(times), np.array(pos), t_arr
        x = x + step * np.array([math.cos(h), math.sin(h)])
        t = (k + 1) * dt
        times.append(t)
        pos.append(x.copy())
    return np.array(times), np.array(pos), None


def _walk_wander(start, speed, turn_noise, noise_dt, t0, t_end, rng, world: World, radius: float,
                 dt=AGENT_DT, heading=None):
    """Knots of a heading random walk from `start` at time t0, kept inside the free region."""
    inner, blocked = _free_region(world, radius)
    cx, cy = (world.bounds[0] + world.bounds[2]) / 2, (world.bounds[1] + world.bounds[3]) / 2
    x = np.array(start, dtype=float)
    h = rng.uniform(-math.pi, math.pi) if heading is None else float(heading)
    times, pos = [t0], [x.copy()]
    t, next_draw = t0, t0
    n = int(math.ceil((t_end - t0) / dt))

    def ok(p):
        q = Point(p)
        return inner.covers(q) and (blocked is None or not blocked.contains(q))

    for k in range(n):
        if t >= next_draw - 1e-12:
            h += turn_noise * math.sqrt(noise_dt) * rng.standard_normal()
            next_draw += noise_dt
        step = speed * dt
        nxt = x + step * np.array([math.cos(h), math.sin(h)])
        if not ok(nxt):
            # turn back toward the middle of the world, with some spread; try a few headings
            home = math.atan2(cy - x[1], cx - x[0])
            for _ in range(16):
                h = home + rng.uniform(-math.pi / 2, math.pi / 2)
                nxt = x + step * np.array([math.cos(h), math.sin(h)])
                if ok(nxt):
                    break
            else:
                nxt = x.copy()  # boxed in: stand this step
        x = nxt
        t = t0 + (k + 1) * dt
        times.append(t)
        pos.append(x.copy())
    return np.array(times), np.array(pos)


def _walk_waypoints(start, waypoints, speed, loop, t_end):
    pts = [np.asarray(start, dtype=float)] + [np.asarray(w, dtype=float) for w in waypoints]
    times, pos = [0.0], [pts[0]]
    t = 0.0
    i = 0
    order = list(range(1, len(pts)))
    while True:
        for j in order:
            d = float(np.hypot(*(pts[j] - pos[-1])))
            if d <= 1e-12:
                continue
            t += d / speed
            times.append(t)
            pos.append(pts[j])
            if t >= t_end:
                return np.array(times), np.array(pos)
        if not loop:
            return np.array(times), np.array(pos)
        order = list(range(len(pts) - 2, -1, -1)) + list(range(1, len(pts)))  # walk back, then forth again
        i += 1
        if i > 10000:
            return np.array(times), np.array(pos)


def make_agent(human: HumanConfig, world: World, t_end: float, rng: np.random.Generator) -> Agent:
    """The simulated (or replayed) person of a scenario's human, with its path known up to `t_end` seconds."""
    b = human.behaviour
    if b.kind == "replay":
        t = np.asarray(b.track_times, dtype=float)
        p = np.asarray(b.track_positions, dtype=float)
        return Agent(human.name, human.radius, t, p, active_from=t[0], active_until=t[-1], kind="replay")
    start = np.asarray(human.start, dtype=float)
    if b.kind == "stand":
        times, pos = np.array([0.0, max(t_end, 1e-3)]), np.array([start, start])
    elif b.kind == "goal":
        times, pos, arrived = _walk_goal(start, b.goal, human.speed, b.heading_noise, b.noise_dt, t_end, rng)
        if arrived is not None and arrived < t_end:
            if b.then == "wander":
                wt, wp = _walk_wander(pos[-1], human.speed, b.turn_noise, b.noise_dt, arrived, t_end, rng, world,
                                      human.radius)
                times, pos = np.concatenate([times, wt[1:]]), np.concatenate([pos, wp[1:]])
            else:
                times, pos = np.append(times, t_end + 1.0), np.vstack([pos, pos[-1]])
    elif b.kind == "waypoints":
        times, pos = _walk_waypoints(start, b.waypoints, human.speed, b.loop, t_end)
    elif b.kind == "wander":
        times, pos = _walk_wander(start, human.speed, b.turn_noise, b.noise_dt, 0.0, t_end, rng, world,
                                  human.radius)
    else:  # pragma: no cover - the scenario reader rejects other kinds
        raise SafeplanError(f"unknown behaviour {b.kind!r}")
    if times[-1] < t_end:
        times, pos = np.append(times, t_end + 1.0), np.vstack([pos, pos[-1]])
    # present (standing at the start) before t = 0
    times, pos = np.concatenate([[-1e6], times]), np.vstack([pos[:1], pos])
    return Agent(human.name, human.radius, times, pos, kind=b.kind)


def make_agents(humans, world: World, t_end: float, seed: int) -> list:
    """One agent per human; human i draws from its own stream `default_rng([seed, i])`."""
    return [make_agent(h, world, t_end, np.random.default_rng([int(seed), i])) for i, h in enumerate(humans)]


def observed_heading(p_prev, p_next, min_step: float = 0.01):
    """The heading (rad) of an observed displacement, or None when it is shorter than `min_step` metres."""
    d = np.asarray(p_next, dtype=float) - np.asarray(p_prev, dtype=float)
    if float(np.hypot(*d)) < min_step:
        return None
    return math.atan2(d[1], d[0])
