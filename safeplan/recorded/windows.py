"""Choosing windows of the ETH/UCY recordings that the robot must cross, and their scenarios (see the
`safeplan.recorded` package docstring for the procedure)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .clear_start import CLEAR_SECONDS, closest_to_start, early_samples, early_segments, window_samples
from .ethucy import SCENES, Recording, RecordingError, load_recording

#: The BA-FRS grid of the windows' scenarios (besides δ): xy cell (m) and belief cells. 41 belief cells cut the
#: belief-resolution allowance of `reach.belief_resolution.belief_allowance` to 0.25 m per m/s of walking speed at
#: the end of the 1.5 s horizon (15 cells: 0.72 m) for about twice the CPU time per prediction; see the guide page
#: "BA-FRS numerics", section "The belief resolution".
BAFRS_OPTIONS = {"cell": 0.25, "belief_cells": 41}


@dataclass(frozen=True)
class Window:
    """A chosen window of a recording and its scenario.

    Parameters
    ----------
    scene : str
        Scene name.
    t0 : float
        Start time, s (recording clock); the scenario's times are relative to it.
    start : tuple of float
        Robot start (x m, y m, heading rad).
    goal : tuple of float
        Robot goal (x, y), m.
    met : int
        People met on the straight path.
    people : tuple of str
        Track ids of the people included.
    thinned : int
        How many more people were left out (beyond `max_humans`).
    data : dict
        The scenario dict (`safeplan.scenario.scenario_from_dict` reads it).
    label : str
        A readable name of the window.
    key : str
        The stable key of its source (used in episode ids).
    """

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
                 dt: float = 0.2, lead_in: float = 0.0) -> list:
    """The chosen windows of one recording (the procedure: see the `safeplan.recorded` package docstring).

    Parameters
    ----------
    rec : Recording
        The recording.
    windows : int
        Most windows to choose.
    duration : float
        Episode length, s.
    path_length : float
        Length of the robot's straight start-goal path, m.
    approach_speed : float
        The robot's cruise speed along the path when choosing, m/s.
    n_angles : int
        Path directions tried (both ways each).
    stride : float
        Spacing of the candidate start times, s.
    meet_distance : float
        Centre-to-centre distance below which a person meets the robot, m.
    clear_start : float
        Nobody may be this close to the start, nor to the robot walking its path, during the first second, m
        (`safeplan.recorded.clear_start`).
    include_distance : float
        People coming this close to the path are included, m.
    max_humans : int
        Most people included (the nearest to the path).
    dt : float
        Time step of the meeting checks, s (the distance from the start is computed exactly).
    lead_in : float
        The lead-in the windows must be clear for, s: the clear-start check covers the tracks extended backward
        by this many seconds as `window_scenarios(lead_in=...)` replays them (0: as recorded). A window clear for
        a lead-in is clear for every shorter one (the extension of a shorter lead-in is part of the longer one),
        as recorded included.

    Returns
    -------
    list of dict
        One dict per window with t0 (s), start (x, y, heading), goal (x, y), met, people (track ids) and
        thinned, best first then by time; windows do not overlap in time.
    """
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
        early = (times - t0) <= CLEAR_SECONDS
        replayed_early = early_segments(early_samples(near, float(t0), duration, rec.step, lead_in))
        best = None
        for k in range(2 * n_angles):
            th = math.pi * k / n_angles
            u = np.array([math.cos(th), math.sin(th)])
            s, g = c - 0.5 * path_length * u, c + 0.5 * path_length * u
            if not all(xmin <= p[0] <= xmax and ymin <= p[1] <= ymax for p in (s, g)):
                continue
            r = _path_positions(s, g, approach_speed, times)
            walking = (times - t0) * approach_speed <= path_length + 1e-9
            if closest_to_start(s, replayed_early) < clear_start:
                continue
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
                heading = th if th <= math.pi else th - 2 * math.pi
                best = (score, {"t0": float(t0), "start": (float(s[0]), float(s[1]), heading),
                                "goal": (float(g[0]), float(g[1])), "met": met, "people": tuple(people),
                                "thinned": thinned})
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
                     r0: float = 0.2, lead_in: float = 0.0, clear_for_lead_in: float | None = None) -> list:
    """The scenarios of the benchmark: up to `windows` windows per scene.

    Every setting not listed here is in the scenario dict and can be changed with a sweep's `set`.

    Parameters
    ----------
    scenes : sequence of str, optional
        Scene names (of SCENES); default all eight scenes.
    windows : int
        Most windows per scene.
    duration : float
        Episode length, s.
    data : str, optional
        The folder of the recordings; default `ethucy_dir()`.
    robot_speed : float
        The car's v_max, m/s; it cruises the path at 0.8 of it when choosing windows.
    omega_max : float
        The car's largest turn rate, rad/s.
    path_length : float
        The robot's straight start-goal distance, m.
    sigma : float
        Heading spread of the rational / irrational model around the observed heading, rad.
    prior : tuple of float
        (P(rational), P(irrational)).
    model_speed : float or str
        The model's walking speed, m/s, or "pNN": that percentile of the scene's recorded speeds.
    sensing_range : float
        People farther from the robot are not predicted, m.
    max_humans : int
        Most people per window.
    include_distance : float
        People coming this close to the path are included, m.
    meet_distance : float
        Distance below which a person meets the robot, m.
    stride : float
        Spacing of the candidate start times, s.
    n_angles : int
        Path directions tried.
    delta : float
        The BA-FRS threshold, 1/rad, below the irrational density 1/(2 pi) = 0.159 so that a person believed
        irrational may take any heading (at or above it no heading would be allowed and the set would stop
        growing).
    r0 : float
        The initial disk of every predictor, m, at least cell / sqrt(2) so that it holds a grid node (reach's
        sets vanish otherwise).
    lead_in : float
        Seconds, 0 (the default: every track exactly as recorded) up to `duration`. When positive, every
        replayed track whose first annotated sample falls after t0 - 1 s is extended backward by `lead_in`
        seconds in a straight line at its first observed velocity (`extend_backward`), so that the person walks
        into view instead of appearing where the recording starts to annotate them; the recorded samples are
        kept as they are, the behaviour's `source` says that the track was extended, and the window's key and
        label carry the lead-in (episode ids of lead-in runs never equal those without).
    clear_for_lead_in : float, optional
        The lead-in the windows are chosen clear for, s, from `lead_in` (the default) up to `duration`: nobody,
        as replayed with this lead-in, comes within 1 m of the robot's start during the first second
        (`find_windows`). Runs with and without a lead-in share their windows when both give the same value
        (the shipped `recorded_loop*` sweeps: 1.5); a window's key and label do not depend on it.

    Returns
    -------
    list of Window
        The windows of every scene, with their scenario dicts.

    Raises
    ------
    RecordingError
        For an unknown scene, an unreadable recording, or an option out of range.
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
    if isinstance(lead_in, bool) or not isinstance(lead_in, (int, float)) or not math.isfinite(lead_in) \
            or not 0 <= lead_in <= duration:
        raise RecordingError(f"lead_in: must be a number of seconds from 0 to the duration ({duration:g} s), "
                             f"got {lead_in!r}")
    if clear_for_lead_in is None:
        clear_for_lead_in = lead_in
    if isinstance(clear_for_lead_in, bool) or not isinstance(clear_for_lead_in, (int, float)) \
            or not math.isfinite(clear_for_lead_in) or not lead_in <= clear_for_lead_in <= duration:
        raise RecordingError(f"clear_for_lead_in: must be a number of seconds from the lead-in ({lead_in:g} s) to "
                             f"the duration ({duration:g} s), got {clear_for_lead_in!r}")
    prior = [float(p) for p in prior]
    if len(prior) != 2 or min(prior) < 0 or abs(sum(prior) - 1) > 1e-9:
        raise RecordingError(f"prior: must be (P(rational), P(irrational)) summing to one, got {prior!r}")
    out = []
    for scene in scenes:
        rec = load_recording(scene, data)
        v_model = _model_speed(rec, model_speed)
        found = find_windows(rec, windows=windows, duration=duration, path_length=path_length,
                             approach_speed=0.8 * robot_speed, n_angles=n_angles, stride=stride,
                             meet_distance=meet_distance, include_distance=include_distance, max_humans=max_humans,
                             lead_in=float(clear_for_lead_in))
        for k, w in enumerate(found):
            data_ = _scenario_dict(rec, w, duration, robot_speed, omega_max, sigma, prior, v_model, sensing_range,
                                   delta, r0, float(lead_in))
            label = f"{scene}#{k}" + (f"+lead{lead_in:g}s" if lead_in > 0 else "")
            key = (f"ethucy/{scene}.txt@t0={w['t0']:.2f},start={_fmt(w['start'])},goal={_fmt(w['goal'])},"
                   f"people={'+'.join(w['people'])},model=ri(sigma={sigma:g},prior={prior[0]:g},v={v_model:.3f}),"
                   f"v_max={robot_speed:g},omega_max={omega_max:g},duration={duration:g},"
                   f"range={sensing_range:g},delta={delta:g},r0={r0:g}" + (f",lead_in={lead_in:g}" if lead_in > 0 else ""))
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
                   prior, v_model: float, sensing_range: float, delta: float, r0: float,
                   lead_in: float = 0.0) -> dict:
    """The scenario (file layout) of one window: replayed people with inline tracks, times relative to t0; with
    `lead_in` > 0 the tracks that start after t0 - 1 s extended backward (`extend_backward`)."""
    t0 = w["t0"]
    by_id = {tr.pid: tr for tr in rec.tracks}
    humans = []
    pts = [np.asarray(w["start"][:2]), np.asarray(w["goal"])]
    for pid in w["people"]:
        tr = by_id[pid]
        t, p, _ = window_samples(tr.times, tr.positions, t0, duration, rec.step)
        if len(t) < 2:
            continue
        source = f"{Path(rec.path).name} pedestrian {pid}"
        first = float(t[0])
        t, p, v0 = window_samples(tr.times, tr.positions, t0, duration, rec.step, lead_in)
        if v0 is not None:
            source += (f", extended backward {lead_in:g} s from its first sample (t = {first:.2f} s) at its first "
                       f"velocity ({v0[0]:.3f}, {v0[1]:.3f}) m/s")
        v = float(np.max(np.hypot(*np.diff(p, axis=0).T) / np.diff(t)))
        humans.append({"name": f"ped{pid}", "speed": round(max(v, 0.1), 3), "radius": 0.2,
                       "behaviour": {"kind": "replay", "times": [round(float(x), 4) for x in t],
                                     "positions": [[round(float(a), 4), round(float(b), 4)] for a, b in p],
                                     "source": source},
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
                      "bafrs": {"delta": float(delta), **BAFRS_OPTIONS},
                      "bayes": {"mass": 0.95, "cell": 0.05}, "frs": {"cell": 0.25}},
        "planner": {"kind": "nlp", "horizon": 3.0, "dt": 0.1, "replan": 0.5},
        "run": {"duration": float(duration), "seed": 0, "sense_dt": 0.1, "sensing_range": float(sensing_range),
                "personal_space": 0.8},
    }
