"""The ETH/UCY recordings: the one parser of their text files, and the tracks of a scene.

A file has one row per line, `frame ped x y` (whitespace-separated; frame id, pedestrian id, position in
metres); blank lines and lines starting with `#` are skipped. `read_ethucy(path, frame_seconds)` checks every
row and raises `RecordingError` naming the file and the line(s) of the first problem:
- a line that does not hold at least 4 numbers, or holds a NaN or an infinity;
- the same pedestrian twice in one frame (a duplicated frame);
- a jump: one pedestrian moving faster than `MAX_SPEED` m/s between two consecutive frames of theirs;
- a file with no rows.

Frame ids have gaps where nobody was annotated, so times are frame ids times the step (`scene_step` seconds per
10 frame ids: 0.4 s, 0.667 s in biwi_eth), never row counts; `load_recording` cuts a person's track where two of
their consecutive frames are more than `MAX_GAP_STEPS` steps apart.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..config.tables import read_text
from ..errors import SafeplanError

SCENES = ("biwi_eth", "biwi_hotel", "crowds_zara01", "crowds_zara02", "crowds_zara03", "students001",
          "students003", "uni_examples")
#: Seconds per 10 frame ids (one row step).
STEP = 0.4
STEP_BIWI_ETH = 10.0 / 15.0
#: A track is cut where one person's consecutive frames are more than this many row steps apart.
MAX_GAP_STEPS = 3
#: The fastest plausible walk or run (m/s) between two consecutive frames of one person; faster is an error.
MAX_SPEED = 10.0


class RecordingError(SafeplanError):
    """A recording that cannot be read, or a window request that cannot be met."""


def ethucy_dir() -> Path:
    """The folder of the ETH/UCY text files.

    Returns
    -------
    pathlib.Path
        The folder named by the environment variable SAFEPLAN_ETHUCY if it is set, else the copy shipped in the
        package (`safeplan/data/ethucy`, with the credits in its README.md).
    """
    env = os.environ.get("SAFEPLAN_ETHUCY")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[1] / "data" / "ethucy"


def scene_step(scene: str) -> float:
    """Seconds per 10 frame ids of a scene's file."""
    return STEP_BIWI_ETH if scene == "biwi_eth" else STEP


def default_step(path) -> float:
    """Seconds per 10 frame ids of an ETH/UCY file from its name: 0.667 s for biwi_eth*, else 0.4 s."""
    return STEP_BIWI_ETH if "biwi_eth" in Path(path).name else STEP


@dataclass(frozen=True)
class EthucyRows:
    """The checked rows of one file: frame ids (N,), pedestrian ids (N,), positions (N, 2) m and the line
    number (1-based) of each row in the file, sorted by pedestrian then frame."""

    path: str
    frames: np.ndarray
    peds: np.ndarray
    xy: np.ndarray
    lines: np.ndarray

    def pedestrian(self, ped) -> tuple:
        """(frames (K,), positions (K, 2)) of one pedestrian id, by frame (K = 0 if absent)."""
        mine = self.peds == ped
        return self.frames[mine], self.xy[mine]

    def pedestrian_ids(self) -> np.ndarray:
        return np.unique(self.peds)


def _fail(path, where: str, problem: str):
    raise RecordingError(f"{path}, {where}: {problem}")


def read_ethucy(path, frame_seconds: float) -> EthucyRows:
    """Read and check one ETH/UCY text file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file.
    frame_seconds : float
        Seconds per frame id (the scene step / 10), for the speed bound.

    Returns
    -------
    EthucyRows, sorted by pedestrian then frame. Raises `RecordingError` naming the file and line(s).
    """
    p = Path(path)
    text = read_text(p, RecordingError, "recording")
    rows, lines = [], []
    for n, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = s.replace(",", " ").split()
        if len(parts) < 4:
            _fail(p, f"line {n}", f"expected 4 columns 'frame ped x y', got {len(parts)}: {s[:60]!r}")
        try:
            vals = [float(v) for v in parts[:4]]
        except ValueError:
            _fail(p, f"line {n}", f"expected 4 numbers 'frame ped x y', got {s[:60]!r}")
        if not all(math.isfinite(v) for v in vals):
            bad = [name for name, v in zip(("frame", "ped", "x", "y"), vals) if not math.isfinite(v)]
            _fail(p, f"line {n}", f"{', '.join(bad)} is not a finite number: {s[:60]!r}")
        rows.append(vals)
        lines.append(n)
    if not rows:
        _fail(p, "line 1", "the file holds no rows 'frame ped x y'")
    a = np.asarray(rows, dtype=float)
    ln = np.asarray(lines, dtype=np.int64)
    order = np.lexsort((a[:, 0], a[:, 1]))
    a, ln = a[order], ln[order]
    same = a[1:, 1] == a[:-1, 1]
    dup = np.flatnonzero(same & (a[1:, 0] == a[:-1, 0]))
    if len(dup):
        i = int(dup[0])
        first, second = sorted((int(ln[i]), int(ln[i + 1])))
        _fail(p, f"lines {first} and {second}", f"pedestrian {a[i, 1]:g} appears twice in frame {a[i, 0]:g} "
                                                f"(a duplicated frame)")
    dt = (a[1:, 0] - a[:-1, 0]) * float(frame_seconds)
    dist = np.hypot(a[1:, 2] - a[:-1, 2], a[1:, 3] - a[:-1, 3])
    with np.errstate(divide="ignore", invalid="ignore"):
        speed = np.where(same, dist / np.where(same, dt, 1.0), 0.0)
    jump = np.flatnonzero(speed > MAX_SPEED)
    if len(jump):
        i = int(jump[0])
        first, second = sorted((int(ln[i]), int(ln[i + 1])))
        _fail(p, f"lines {first} and {second}",
              f"pedestrian {a[i, 1]:g} moves {dist[i]:.4g} m in {dt[i]:.4g} s between frames {a[i, 0]:g} and "
              f"{a[i + 1, 0]:g} ({speed[i]:.4g} m/s, faster than the plausible {MAX_SPEED:g} m/s)")
    return EthucyRows(str(p), a[:, 0].copy(), a[:, 1].copy(), a[:, 2:4].copy(), ln)


@dataclass(frozen=True)
class Track:
    """One person's recorded path (sorted by time, no gaps).

    Parameters
    ----------
    pid : str
        Track id: the pedestrian id, with a suffix ".k" for the k-th piece of a track cut at a gap.
    times : numpy.ndarray, shape (K,)
        Times, s (recording clock), increasing.
    positions : numpy.ndarray, shape (K, 2)
        Positions, m.
    """

    pid: str
    times: np.ndarray
    positions: np.ndarray

    def position_at(self, t) -> np.ndarray:
        """Positions at given times (linear between samples; clamped outside the track).

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times, s (recording clock).

        Returns
        -------
        numpy.ndarray, shape (T, 2)
            Positions, m.
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        return np.column_stack([np.interp(t, self.times, self.positions[:, k]) for k in range(2)])

    def present(self, t) -> np.ndarray:
        """Whether the track covers given times.

        Parameters
        ----------
        t : float or array_like
            Times, s (recording clock).

        Returns
        -------
        numpy.ndarray of bool
            times[0] <= t <= times[-1], of the shape of `t`.
        """
        t = np.asarray(t, dtype=float)
        return (t >= self.times[0]) & (t <= self.times[-1])

    def speeds(self) -> np.ndarray:
        """Speeds between consecutive samples.

        Returns
        -------
        numpy.ndarray, shape (K-1,)
            Speeds, m/s.
        """
        return np.hypot(*np.diff(self.positions, axis=0).T) / np.diff(self.times)


@dataclass(frozen=True)
class Recording:
    """A scene's recorded tracks, as `load_recording` returns them.

    Parameters
    ----------
    scene : str
        Scene name (one of SCENES).
    path : str
        The file read.
    step : float
        Seconds per 10 frame ids.
    tracks : tuple of Track
        The tracks of two or more rows.
    extent : tuple of float
        (xmin, ymin, xmax, ymax), m: the 2nd-98th percentile box of all positions.
    """

    scene: str
    path: str
    step: float
    tracks: tuple
    extent: tuple

    @property
    def t_range(self) -> tuple:
        """(first, last) time of any track, s (recording clock)."""
        return (min(float(t.times[0]) for t in self.tracks), max(float(t.times[-1]) for t in self.tracks))

    def speed_percentile(self, q: float) -> float:
        """A percentile of all recorded step speeds.

        Parameters
        ----------
        q : float
            Percentile, 0-100.

        Returns
        -------
        float
            The q-th percentile of the speeds between consecutive samples of every track, m/s.
        """
        return float(np.percentile(np.concatenate([t.speeds() for t in self.tracks if len(t.times) > 1]), q))


@lru_cache(maxsize=16)
def load_recording(scene: str, data: str | None = None) -> Recording:
    """Read one ETH/UCY file into tracks (cached per scene and folder).

    Parameters
    ----------
    scene : str
        The file's name without .txt, one of SCENES.
    data : str, optional
        The folder of the files; default `ethucy_dir()`.

    Returns
    -------
    Recording
        The scene's tracks; a track is cut where one person's consecutive frames are more than MAX_GAP_STEPS
        steps apart.

    Raises
    ------
    RecordingError
        For an unknown scene or a missing file, naming the file and line of any bad row (see `read_ethucy`), or
        when the scene has no track of two or more rows.
    """
    if scene not in SCENES:
        raise RecordingError(f"scene {scene!r} is not one of {', '.join(SCENES)}")
    folder = Path(data) if data else ethucy_dir()
    f = folder / f"{scene}.txt"
    if not f.is_file() and not f.is_dir():
        raise RecordingError(f"{f}: no such recording; set SAFEPLAN_ETHUCY to the folder of the ETH/UCY files")
    step = scene_step(scene)
    rows = read_ethucy(f, step / 10.0)
    tracks = []
    for pid in rows.pedestrian_ids():
        frames, xy = rows.pedestrian(pid)
        cuts = np.flatnonzero(np.diff(frames) > 10 * MAX_GAP_STEPS) + 1
        for k, (a, b) in enumerate(zip(np.r_[0, cuts], np.r_[cuts, len(frames)])):
            if b - a < 2:
                continue
            name = f"{int(pid)}" if len(cuts) == 0 else f"{int(pid)}.{k}"
            tracks.append(Track(name, frames[a:b] * step / 10.0, xy[a:b].copy()))
    if not tracks:
        raise RecordingError(f"{f}: no pedestrian has two or more rows; nothing to replay")
    lo, hi = np.percentile(rows.xy, 2, axis=0), np.percentile(rows.xy, 98, axis=0)
    return Recording(scene, str(f), step, tuple(tracks), (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])))
