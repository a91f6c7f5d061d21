"""The recorded-pedestrian benchmark: windows of the ETH/UCY recordings that the robot must cross.

Each window is a scenario (a dict in the scenario file layout, `safeplan.scenario.scenario_from_dict`) in which
the people replay their recorded tracks and do not react to the robot, and the robot crosses the scene between
two points chosen so that its straight path meets people. The robot does not know where anyone is going: each
person is modelled as rational / irrational around the heading last observed (`nominal = "observed"`), so the
BA-FRS, the Bayesian set and the full FRS all predict from the same model.

Recordings (`load_recording`): `frame ped x y` rows in metres; 10 frame ids are 0.4 s in every file but
`biwi_eth` (0.667 s); frame ids have gaps where nobody was annotated, so times are frame ids times the step,
never row counts; a track is cut where one person's consecutive frames are more than `MAX_GAP_STEPS` steps apart.

Choosing a window (`find_windows`), per scene, deterministic (no randomness):
1. candidate start times t0 every `stride` seconds; the robot's straight path is a segment of length
   `path_length` through the median position of the people present in [t0, t0 + duration / 2], at each of
   `n_angles` directions (both ways), inside the scene's extent (the 2nd-98th percentile box of all positions);
2. along that path at `approach_speed` (m/s, the robot's cruise), a person "meets" the robot when their
   centre-to-centre distance drops below `meet_distance` (m) while the robot is still walking the path;
3. a candidate is kept when at least one person meets the robot and nobody is within `clear_start` (m) of the
   start during the first second; its people are those who come within `include_distance` (m) of the path, the
   `max_humans` nearest to it if there are more (the crowd is *thinned*: the others are left out of the episode,
   which happens in the dense student scenes; `Window.thinned` counts them); the score is the number met minus
   the number left out, then the number met, then fewer people;
4. the best-scoring windows that do not overlap in time are taken, up to `windows` per scene.

The people in a window's scenario are those present during [t0 - 1 s, t0 + duration + 2 s] who come within
`include_distance` of the path; times are relative to t0 (a person can be present before it).

`window_scenarios(**params)` is what a sweep file's `[[recorded]]` table calls. The tables of the benchmark (per
scene and overall: success, collisions, minimum distance, time to goal, coverage of the true future positions
at every look-ahead, conservativeness against the full FRS) come from `safeplan.summary.recorded_tables` over
the sweep's rows.

Data: `ethucy_dir()`: the eight files shipped in `safeplan/data/ethucy/` (credits in its README.md), or the folder
named by the environment variable SAFEPLAN_ETHUCY.
Credit: ETH (biwi_*) Pellegrini et al., ICCV 2009; UCY (crowds_*, students*, uni_examples) Lerner et al.,
Computer Graphics Forum 2007 (as distributed with Trajectron++).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import SafeplanError

SCENES = ("biwi_eth", "biwi_hotel", "crowds_zara01", "crowds_zara02", "crowds_zara03", "students001",
          "students003", "uni_examples")
#: Seconds per 10 frame ids (one row step).
STEP = 0.4
STEP_BIWI_ETH = 10.0 / 15.0
#: A track is cut where one person's consecutive frames are more than this many row steps apart.
MAX_GAP_STEPS = 3


class RecordingError(SafeplanError):
    """A recording that cannot be read, or a window request that cannot be met."""


def ethucy_dir() -> Path:
    """The folder of the ETH/UCY text files: the copy shipped in the package (`safeplan/data/ethucy`, with the
    credits in its README.md), or the folder named by the environment variable SAFEPLAN_ETHUCY if it is set."""
    env = os.environ.get("SAFEPLAN_ETHUCY")
    if env:
        return Path(env)
    return Path(__file__).resolve().parent / "data" / "ethucy"


@dataclass(frozen=True)
class Track:
    """One person's recorded path: id, times (K,) s, positions (K, 2) m (sorted by time, no gaps)."""

    pid: str
    times: np.ndarray
    positions: np.ndarray

    def position_at(self, t) -> np.ndarray:
        """Positions (T, 2) at times t (linear between samples; clamped outside the track)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        return np.column_stack([np.interp(t, self.times, self.positions[:, k]) for k in range(2)])

    def present(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return (t >= self.times[0]) & (t <= self.times[-1])

    def speeds(self) -> np.ndarray:
        """Speeds (K-1,) m/s between consecutive samples."""
        return np.hypot(*np.diff(self.positions, axis=0).T) / np.diff(self.times)


@dataclass(frozen=True)
class Recording:
    """A scene's tracks, its row step (s per 10 frame ids) and its extent (xmin, ymin, xmax, ymax) m."""

    scene: str
    path: str
    step: float
    tracks: tuple
    extent: tuple

    @property
    def t_range(self) -> tuple:
        return (min(float(t.times[0]) for t in self.tracks), max(float(t.times[-1]) for t in self.tracks))

    def speed_percentile(self, q: float) -> float:
        """The q-th percentile (0-100) of all recorded step speeds (m/s)."""
        return float(np.percentile(np.concatenate([t.speeds() for t in self.tracks if len(t.times) > 1]), q))


def scene_step(scene: str) -> float:
    """Seconds per 10 frame ids of a scene's file."""
    return STEP_BIWI_ETH if scene == "biwi_eth" else STEP


@lru_cache(maxsize=16)
def load_recording(scene: str, data: str | None = None) -> Recording:
    """Read one ETH/UCY file (`scene` is its name without .txt, one of SCENES) into tracks."""
    if scene not in SCENES:
        raise RecordingError(f"scene {scene!r} is not one of {', '.join(SCENES)}")
    path = Path(data) if data else ethucy_dir()
    f = path / f"{scene}.txt"
    try:
        rows = np.loadtxt(f, ndmin=2)
    except (OSError, ValueError) as exc:
        raise RecordingError(f"{f}: cannot read the recording ({exc}); set SAFEPLAN_ETHUCY to the folder of the "
                             f"ETH/UCY files") from None
    if rows.shape[1] < 4:
        raise RecordingError(f"{f}: expected rows 'frame ped x y', got {rows.shape[1]} columns")
    step = scene_step(scene)
    tracks = []
    for pid in np.unique(rows[:, 1]):
        mine = rows[rows[:, 1] == pid]
        mine = mine[np.argsort(mine[:, 0])]
        frames = mine[:, 0]
        cuts = np.flatnonzero(np.diff(frames) > 10 * MAX_GAP_STEPS) + 1
        for k, (a, b) in enumerate(zip(np.r_[0, cuts], np.r_[cuts, len(mine)])):
            if b - a < 2:
                continue
            name = f"{int(pid)}" if len(cuts) == 0 else f"{int(pid)}.{k}"
            tracks.append(Track(name, frames[a:b] * step / 10.0, mine[a:b, 2:4].copy()))
    xy = rows[:, 2:4]
    lo, hi = np.percentile(xy, 2, axis=0), np.percentile(xy, 98, axis=0)
    return Recording(scene, str(f), step, tuple(tracks), (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))


@dataclass(frozen=True)
class Window:
    """A chosen window: scene, start time t0 (s, recording clock), robot start (x, y, heading) and goal (x, y),
    the people met on the straight path, the people included (track ids), how many more were left out (thinned),
    and the scenario dict (`data`), its `label`
    and the stable `key` of its source."""

    scene: str
    t0: float
    start: tuple
    goal: tuple
    met: int
    people: tuple
    thinned: int
    data: dict
    label: str
    key: str


def _segments_near(tracks, t0: float, t1: float):
    """Tracks overlapping [t0, t1]."""
    return [tr for tr in tracks if tr.times[-1] >= t0 and tr.times[0] <= t1]


def _path_positions(start, goal, speed: float, times):
    """The robot on its straight path at `speed` from `start` (at times[0]) to `goal`, then standing: (T, 2)."""
    s, g = np.asarray(start, float), np.asarray(goal, float)
    length = float(np.hypot(*(g - s)))
    d = np.minimum((np.asarray(times) - times[0]) * speed, length)
    return s + d[:, None] * (g - s) / max(length, 1e-12)


def _distance_to_segment(points, a, b) -> np.ndarray:
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(ab @ ab, 1e-12), 0.0, 1.0)
    return np.hypot(*(points - (a + t[:, None] * ab)).T)


def find_windows(rec: Recording, windows: int = 2, duration: float = 12.0, path_length: float = 6.0,
                 approach_speed: float = 0.8, n_angles: int = 6, stride: float = 4.0, meet_distance: float = 1.0,
                 clear_start: float = 1.0, include_distance: float = 4.0, max_humans: int = 8,
                 dt: float = 0.2) -> list:
    """The chosen windows of one recording (see the module docstring): a list of dicts with t0, start (x, y,
    heading), goal, met, people (track ids), best first then by time."""
    xmin, ymin, xmax, ymax = rec.extent
    t_lo, t_hi = rec.t_range
    candidates = []
    for t0 in np.arange(t_lo + 1.0, t_hi - duration - 2.0, stride):
        t1 = t0 + duration
        near = _segments_near(rec.tracks, t0 - 1.0, t1 + 2.0)
        present = [tr.position_at(np.arange(t0, t0 + duration / 2, 1.0))[tr.present(np.arange(t0, t0 + duration / 2,
                                                                                               1.0))]
                   for tr in near]
        pts = np.concatenate([p for p in present if len(p)] or [np.zeros((0, 2))])
        if len(pts) == 0:
            continue
        c = np.median(pts, axis=0)
        times = np.arange(t0, t1 + 1e-9, dt)
        tracks = [(tr.pid, on, tr.position_at(times)) for tr in near for on in [tr.present(times)] if on.any()]
        early = (times - t0) <= 1.0
        best = None
        for k in range(2 * n_angles):
            th = math.pi * k / n_angles
            u = np.array([math.cos(th), math.sin(th)])
            s, g = c - 0.5 * path_length * u, c + 0.5 * path_length * u
            if not all(xmin <= p[0] <= xmax and ymin <= p[1] <= ymax for p in (s, g)):
                continue
            r = _path_positions(s, g, approach_speed, times)
            walking = (times - t0) * approach_speed <= path_length + 1e-9
            met, people, blocked = 0, [], False
            for pid, on, h in tracks:
                d = np.hypot(*(h - r).T)
                if np.any(on & early & (d < clear_start)):
                    blocked = True
                    break
                met += bool(np.any(on & walking & (d < meet_distance)))
                gap = float(np.min(_distance_to_segment(h[on], s, g)))
                if gap < include_distance:
                    people.append((gap, pid))
            if blocked or met == 0:
                continue
            people.sort()
            thinned = max(0, len(people) - max_humans)
            people = [pid for _, pid in people[:max_humans]]
            score = (met - thinned, met, -len(people))
            if best is None or score > best[0]:
                best = (score, dict(t0=float(t0), start=(float(s[0]), float(s[1]), th if th <= math.pi else th - 2
                                                         * math.pi), goal=(float(g[0]), float(g[1])), met=met,
                                    people=tuple(people), thinned=thinned))
        if best is not None:
            candidates.append(best)
    candidates.sort(key=lambda c: (c[0], -c[1]["t0"]), reverse=True)
    chosen = []
    for _, w in candidates:
        if all(abs(w["t0"] - o["t0"]) >= duration + 2.0 for o in chosen):
            chosen.append(w)
        if len(chosen) == windows:
            break
    return chosen


def window_scenarios(scenes=None, windows: int = 2, duration: float = 12.0, data: str | None = None,
                     robot_speed: float = 1.0, omega_max: float = 1.1, path_length: float = 6.0,
                     sigma: float = 0.3, prior=(0.9, 0.1), model_speed: float | str = "p90",
                     sensing_range: float = 5.0, max_humans: int = 6, include_distance: float = 4.0,
                     meet_distance: float = 1.0, stride: float = 4.0, n_angles: int = 6, delta: float = 0.1,
                     r0: float = 0.2) -> list:
    """The scenarios of the benchmark: up to `windows` windows per scene (default all eight scenes).

    robot_speed (m/s, the car's v_max; it cruises the path at 0.8 of it when choosing windows), omega_max (rad/s),
    path_length (m): the robot's straight start-goal distance; duration (s): episode length; sigma (rad) and prior
    (P(rational), P(irrational)): the rational / irrational model around the observed heading; model_speed (m/s,
    or "pNN": that percentile of the scene's recorded speeds): the model's walking speed; sensing_range (m):
    people farther from the robot are not predicted; delta (1/rad): the BA-FRS threshold, below the irrational
    density 1/(2 pi) = 0.159 so that a person believed irrational may take any heading (at or above it no heading
    would be allowed and the set would stop growing); r0 (m): the initial disk of every predictor, at least
    cell / sqrt(2) so that it holds a grid node (reach's sets vanish otherwise). Every other setting is in the
    scenario dict and can be changed with a sweep's `set`. Returns a list of `Window`.
    """
    scenes = list(SCENES) if scenes is None else list(scenes)
    for s in scenes:
        if s not in SCENES:
            raise RecordingError(f"scenes: {s!r} is not one of {', '.join(SCENES)}")
    for name, v in (("windows", windows), ("max_humans", max_humans), ("n_angles", n_angles)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise RecordingError(f"{name}: must be a positive integer, got {v!r}")
    for name, v in (("duration", duration), ("robot_speed", robot_speed), ("omega_max", omega_max),
                    ("path_length", path_length), ("sigma", sigma), ("sensing_range", sensing_range),
                    ("include_distance", include_distance), ("meet_distance", meet_distance), ("stride", stride),
                    ("delta", delta), ("r0", r0)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise RecordingError(f"{name}: must be a positive number, got {v!r}")
    prior = [float(p) for p in prior]
    if len(prior) != 2 or min(prior) < 0 or abs(sum(prior) - 1) > 1e-9:
        raise RecordingError(f"prior: must be (P(rational), P(irrational)) summing to one, got {prior!r}")
    out = []
    for scene in scenes:
        rec = load_recording(scene, data)
        v_model = _model_speed(rec, model_speed)
        found = find_windows(rec, windows=windows, duration=duration, path_length=path_length,
                             approach_speed=0.8 * robot_speed, n_angles=n_angles, stride=stride,
                             meet_distance=meet_distance, include_distance=include_distance, max_humans=max_humans)
        for k, w in enumerate(found):
            data_ = _scenario_dict(rec, w, duration, robot_speed, omega_max, sigma, prior, v_model, sensing_range,
                                   delta, r0)
            label = f"{scene}#{k}"
            key = (f"ethucy/{scene}.txt@t0={w['t0']:.2f},start={_fmt(w['start'])},goal={_fmt(w['goal'])},"
                   f"people={'+'.join(w['people'])},model=ri(sigma={sigma:g},prior={prior[0]:g},v={v_model:.3f}),"
                   f"v_max={robot_speed:g},omega_max={omega_max:g},duration={duration:g},"
                   f"range={sensing_range:g},delta={delta:g},r0={r0:g}")
            out.append(Window(scene, w["t0"], w["start"], w["goal"], w["met"], w["people"], w["thinned"], data_,
                              label, key))
    return out


def _fmt(v) -> str:
    return "(" + ",".join(f"{x:.2f}" for x in v) + ")"


def _model_speed(rec: Recording, model_speed) -> float:
    if isinstance(model_speed, str):
        if not (model_speed.startswith("p") and model_speed[1:].replace(".", "", 1).isdigit()):
            raise RecordingError(f"model_speed: a speed in m/s or 'pNN' (a percentile of the scene's speeds), "
                                 f"got {model_speed!r}")
        return max(0.1, rec.speed_percentile(float(model_speed[1:])))
    if isinstance(model_speed, bool) or not isinstance(model_speed, (int, float)) or model_speed <= 0:
        raise RecordingError(f"model_speed: must be positive (m/s) or 'pNN', got {model_speed!r}")
    return float(model_speed)


def _scenario_dict(rec: Recording, w: dict, duration: float, robot_speed: float, omega_max: float, sigma: float,
                   prior, v_model: float, sensing_range: float, delta: float, r0: float) -> dict:
    """The scenario (file layout) of one window: replayed people with inline tracks, times relative to t0."""
    t0 = w["t0"]
    by_id = {tr.pid: tr for tr in rec.tracks}
    humans = []
    pts = [np.asarray(w["start"][:2]), np.asarray(w["goal"])]
    for pid in w["people"]:
        tr = by_id[pid]
        keep = (tr.times >= t0 - 1.0 - rec.step) & (tr.times <= t0 + duration + 2.0 + rec.step)
        t, p = tr.times[keep] - t0, tr.positions[keep]
        if len(t) < 2:
            continue
        v = float(np.max(np.hypot(*np.diff(p, axis=0).T) / np.diff(t)))
        humans.append({"name": f"ped{pid}", "speed": round(max(v, 0.1), 3), "radius": 0.2,
                       "behaviour": {"kind": "replay", "times": [round(float(x), 4) for x in t],
                                     "positions": [[round(float(a), 4), round(float(b), 4)] for a, b in p],
                                     "source": f"{Path(rec.path).name} pedestrian {pid}"},
                       "model": {"kind": "rational_irrational", "sigma": float(sigma), "nominal": "observed",
                                 "speed": round(v_model, 3), "prior": list(prior)}})
        pts.append(p)
    allp = np.vstack([np.atleast_2d(x) for x in pts])
    lo, hi = allp.min(axis=0) - 1.5, allp.max(axis=0) + 1.5
    return {
        "name": f"{rec.scene}@{t0:.1f}s",
        "description": f"{rec.scene} from t = {t0:.1f} s: the robot crosses from {_fmt(w['start'][:2])} to "
                       f"{_fmt(w['goal'])}; {w['met']} recorded people meet its straight path",
        "world": {"bounds": [float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])]},
        "robot": {"start": [float(x) for x in w["start"]], "goal": [float(x) for x in w["goal"]],
                  "goal_tolerance": 0.3, "v_max": float(robot_speed), "omega_max": float(omega_max), "radius": 0.2},
        "humans": humans,
        "predictor": {"kind": "bafrs", "horizon": 1.5, "step": 0.25, "gamma": 1.0, "r0": float(r0),
                      "bafrs": {"delta": float(delta), "cell": 0.25, "belief_cells": 15},
                      "bayes": {"mass": 0.95, "cell": 0.05}, "frs": {"cell": 0.25}},
        "planner": {"kind": "nlp", "horizon": 3.0, "dt": 0.1, "replan": 0.5},
        "run": {"duration": float(duration), "seed": 0, "sense_dt": 0.1, "sensing_range": float(sensing_range),
                "personal_space": 0.8},
    }
