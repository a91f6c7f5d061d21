"""The full log of one closed-loop episode, saved and loaded as JSON or NPZ (never pickle).

`Episode` holds
- the scenario it ran (`scenario`, the typed `safeplan.scenario.Scenario`; a dict in the file layout given to
  the constructor is read with `scenario_from_dict`; files store `Scenario.to_dict()`, enough to run it
  again), the predictor and planner kinds and the seed;
- the robot: `times` (M,) s, `states` (M, 4) = (x, y, heading, speed), `controls` (M-1, 2) = (v, omega) held
  over [times[j], times[j+1]] (the exact Dubins arcs between the logged states);
- the people: `human_names`, `human_radii` (H,), `human_times` (K,) s and `human_positions` (H, K, 2) m (their
  true paths, linear between these knots, logged beyond the episode's end by the prediction horizon so the
  predictions can be scored), `human_active` (H, K) whether each is present;
- one `Step` per replan (`safeplan.episode_steps`): the robot state, per person what the robot observed, its belief, the predicted
  `reach.Occupancy` and the prediction's wall time and timing split, the plan (`Plan.to_dict()`) and its time;
- `outcome`: end_reason ("goal", "timeout", "collision"), end_time, time_to_goal, collisions, wall_time.

`save(path)` writes `.json` (one JSON document; occupancies as hex WKB, exact: `reach.Occupancy.to_dict`) or
`.npz` (the arrays natively plus the rest as one JSON string); `Episode.load(path)` reads either, including
files whose occupancies were written as WKT by earlier versions. Non-finite floats are written as JSON's common
extension `Infinity` / `NaN`, which Python reads back.
"""
from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .episode_steps import HumanStep, Step
from .errors import EpisodeError, SafeplanError
from .jsonable import to_jsonable
from .metrics import compute_metrics, robot_positions_at
from .scenario import Scenario, scenario_from_dict

FORMAT_VERSION = 1
# HumanStep and Step live in `safeplan.episode_steps`; `safeplan.episode.HumanStep` / `.Step` keep working
__all__ = ["Episode", "HumanStep", "Step", "FORMAT_VERSION"]
_ARRAYS = ("times", "states", "controls", "human_radii", "human_times", "human_positions", "human_active")


@dataclass
class Episode:
    """The log of one closed-loop run; see the module docstring.

    `simulate` builds it; `save` / `load` write and read it as JSON or NPZ.

    Parameters
    ----------
    scenario : safeplan.scenario.Scenario or dict
        The scenario that ran; a dict in the scenario file layout is read with `scenario_from_dict`.
    predictor : str
        The predictor kind.
    planner : str
        The planner kind.
    seed : int
        The random seed of the run.
    times : numpy.ndarray of float, shape (M,)
        The robot's logged times (s).
    states : numpy.ndarray of float, shape (M, 4)
        The robot states (x, y, heading, speed) at `times` (m, m, rad, m/s).
    controls : numpy.ndarray of float, shape (M-1, 2)
        The controls (v, omega) (m/s, rad/s) held over [times[j], times[j+1]]: the exact Dubins arcs between
        the logged states.
    human_names : list of str
        The H people's names.
    human_radii : numpy.ndarray of float, shape (H,)
        The people's radii (m).
    human_times : numpy.ndarray of float, shape (K,)
        The knots (s) of the people's true paths, logged beyond the episode's end by the prediction horizon so
        the predictions can be scored.
    human_positions : numpy.ndarray of float, shape (H, K, 2)
        The people's true positions (m) at `human_times` (linear between them).
    human_active : numpy.ndarray of bool, shape (H, K)
        Whether each person is present at each knot.
    steps : list of Step
        One entry per replan.
    outcome : dict
        end_reason ("goal", "timeout", "collision"), end_time (s), time_to_goal (s or None), collisions,
        wall_time (s).
    info : dict, optional
        Further JSON-ready information about the run.

    Raises
    ------
    SafeplanError
        When `scenario` is neither a `Scenario` nor a dict (and a `ScenarioError` for a malformed dict).
    """

    scenario: Scenario
    predictor: str
    planner: str
    seed: int
    times: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    human_names: list
    human_radii: np.ndarray
    human_times: np.ndarray
    human_positions: np.ndarray
    human_active: np.ndarray
    steps: list
    outcome: dict
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if isinstance(self.scenario, dict):
            self.scenario = scenario_from_dict(self.scenario, source="<episode scenario>")
        elif not isinstance(self.scenario, Scenario):
            raise SafeplanError(f"Episode.scenario must be a Scenario (or its dict), "
                                f"got {type(self.scenario).__name__}")

    # -- convenient views -----------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def label(self) -> str:
        return f"{self.predictor} + {self.planner}"

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])

    def human_position(self, i: int, t) -> np.ndarray:
        """Person i's true position(s) at time(s) t (linear between the logged knots).

        Parameters
        ----------
        i : int
            The person's index (into `human_names`).
        t : float or array_like of float, shape (N,)
            Time(s) (s); outside [human_times[0], human_times[-1]] the end positions are held.

        Returns
        -------
        numpy.ndarray of float, shape (2,) or (N, 2)
            The position(s) (m): (2,) for a scalar `t`.
        """
        tt = np.asarray(t, dtype=float)
        out = np.stack([np.interp(tt.reshape(-1), self.human_times, self.human_positions[i, :, k])
                        for k in range(2)], axis=-1)
        return out[0] if tt.ndim == 0 else out

    def human_present(self, i: int, t: float) -> bool:
        """Whether person i is present at time t.

        Parameters
        ----------
        i : int
            The person's index (into `human_names`).
        t : float
            The time (s).

        Returns
        -------
        bool
            True at a knot where `human_active` is true, and between two knots where it is true at both (the
            presence flags interpolated linearly are 1).
        """
        return bool(np.interp(t, self.human_times, self.human_active[i].astype(float)) >= 1.0 - 1e-9)

    def robot_position(self, t) -> np.ndarray:
        """The robot centre at time(s) t, on the exact Dubins arcs.

        Parameters
        ----------
        t : float or array_like of float, shape (N,)
            Time(s) (s) within [times[0], times[-1]].

        Returns
        -------
        numpy.ndarray of float, shape (2,) or (N, 2)
            The position(s) (m): (2,) for a scalar `t`.
        """
        tt = np.asarray(t, dtype=float)
        out = robot_positions_at(self.times, self.states, self.controls, tt.reshape(-1))
        return out[0] if tt.ndim == 0 else out

    def metrics(self, **kwargs) -> dict:
        """The episode's metrics: `safeplan.metrics.compute_metrics(self, **kwargs)`.

        Parameters
        ----------
        **kwargs
            Passed to `compute_metrics` (`personal_space`, m).

        Returns
        -------
        dict
            The metrics, as `compute_metrics` returns them.
        """
        return compute_metrics(self, **kwargs)

    def scenario_object(self) -> Scenario:
        """The `Scenario` this episode ran (the same as `scenario`; kept for older code)."""
        return self.scenario

    def __repr__(self):
        return (f"Episode({self.name!r}, {self.label}, seed {self.seed}, {len(self.steps)} steps, "
                f"{self.outcome.get('end_reason')} at {self.outcome.get('end_time', float('nan')):.2f} s)")

    # -- serialisation ------------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Everything as one JSON-ready dict.

        Returns
        -------
        dict
            {"format": "safeplan-episode", "version": ..., "scenario": `Scenario.to_dict()`, the kinds, seed,
            names, steps (occupancies as exact hex WKB), outcome, info, and the arrays as nested lists}; read back by
            `from_dict`.
        """
        d = self._meta()
        for k in _ARRAYS:
            d[k] = np.asarray(getattr(self, k)).tolist()
        return d

    def _meta(self) -> dict:
        return {"format": "safeplan-episode", "version": FORMAT_VERSION, "scenario": self.scenario.to_dict(),
                "predictor": self.predictor, "planner": self.planner, "seed": self.seed,
                "human_names": list(self.human_names), "steps": [s.to_dict() for s in self.steps],
                "outcome": to_jsonable(self.outcome), "info": to_jsonable(self.info)}

    @classmethod
    def from_dict(cls, d: dict, source: str = "<dict>") -> Episode:
        """The episode of a dict written by `to_dict`.

        Parameters
        ----------
        d : dict
            The dict, as `to_dict` writes it (the arrays may be lists or numpy arrays).
        source : str, optional
            What names the dict in errors (a file name), default "<dict>".

        Returns
        -------
        Episode
            The episode.

        Raises
        ------
        EpisodeError
            Naming the source and the missing or malformed field, for a dict that is not a safeplan episode, is of a
            newer format version, or misses or garbles a field.
        """
        if not isinstance(d, dict) or d.get("format") != "safeplan-episode":
            raise EpisodeError(f"{source}: not a safeplan episode (the 'format' field is missing or different)")
        try:
            version = int(d.get("version", 0))
        except (TypeError, ValueError):
            raise EpisodeError(f"{source}: version: must be an integer, got {d.get('version')!r}") from None
        if version > FORMAT_VERSION:
            raise EpisodeError(f"{source}: episode format version {version} is newer than this safeplan's "
                               f"({FORMAT_VERSION})")
        missing = [k for k in ("scenario", "predictor", "planner", "seed", "human_names", "steps", "outcome",
                               *_ARRAYS) if k not in d]
        if missing:
            raise EpisodeError(f"{source}: not a complete safeplan episode: missing {', '.join(missing)}")
        try:
            arrays = {k: np.asarray(d[k], dtype=bool if k == "human_active" else float) for k in _ARRAYS}
            n_h = len(d["human_names"])
            arrays["human_positions"] = arrays["human_positions"].reshape(n_h, -1, 2)
            arrays["human_active"] = arrays["human_active"].reshape(n_h, -1)
            arrays["controls"] = arrays["controls"].reshape(-1, 2)
            arrays["states"] = arrays["states"].reshape(-1, 4)
            if not isinstance(d["scenario"], dict):
                raise TypeError(f"scenario: must be a table, got {type(d['scenario']).__name__}")
            scenario = scenario_from_dict(d["scenario"], source=f"{source}: scenario")
            return cls(scenario=scenario, predictor=d["predictor"], planner=d["planner"], seed=int(d["seed"]),
                       human_names=list(d["human_names"]), steps=[Step.from_dict(s) for s in d["steps"]],
                       outcome=dict(d["outcome"]), info=dict(d.get("info", {})), **arrays)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            what = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
            raise EpisodeError(f"{source}: a malformed safeplan episode ({what})") from None

    def save(self, path) -> Path:
        """Write the episode to a file.

        `.json` is one JSON document (occupancies as exact hex WKB); `.npz` stores the arrays natively plus the
        rest as one JSON string. Non-finite floats are written as JSON's common extension `Infinity` / `NaN`. An
        existing file at `path` is replaced.

        Parameters
        ----------
        path : str or os.PathLike
            The file; its suffix, `.json` or `.npz`, selects the format.

        Returns
        -------
        pathlib.Path
            The path written.

        Raises
        ------
        SafeplanError
            When the suffix is neither `.json` nor `.npz`.
        """
        p = Path(path)
        if p.suffix == ".json":
            p.write_text(json.dumps(self.to_dict()))
        elif p.suffix == ".npz":
            arrays = {k: np.asarray(getattr(self, k)) for k in _ARRAYS}
            np.savez_compressed(p, meta=np.array(json.dumps(self._meta())), **arrays)
        else:
            raise SafeplanError(f"{p}: an episode is saved as .json or .npz, not {p.suffix or 'no extension'!r}")
        return p

    @classmethod
    def load(cls, path) -> Episode:
        """Read an episode written by `save` (.json or .npz; no pickle).

        Files whose occupancies were written as WKT by earlier versions are read too.

        Parameters
        ----------
        path : str or os.PathLike
            The episode file, ending in `.json` or `.npz`.

        Returns
        -------
        Episode
            The episode.

        Raises
        ------
        EpisodeError
            Naming the file, for a wrong suffix, a directory, a missing or unreadable file, a cut or invalid JSON
            document (with its line and column), an npz without the episode's `meta` entry or arrays, or a
            malformed field.
        """
        p = Path(path)
        if p.suffix not in (".json", ".npz"):
            raise EpisodeError(f"{p}: an episode file ends in .json or .npz, not {p.suffix or 'no extension'!r}")
        if p.is_dir():
            raise EpisodeError(f"{p}: is a directory, not an episode file")
        if not p.is_file():
            raise EpisodeError(f"{p}: no such episode file")
        if p.suffix == ".json":
            try:
                d = json.loads(p.read_bytes())
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                where = f" at line {exc.lineno} column {exc.colno}" if isinstance(exc, json.JSONDecodeError) else ""
                raise EpisodeError(f"{p}: not a complete JSON episode (cut or corrupted{where}: "
                                   f"{getattr(exc, 'msg', exc)})") from None
            except OSError as exc:
                raise EpisodeError(f"{p}: cannot be read: {exc.strerror or exc}") from None
            return cls.from_dict(d, source=str(p))
        try:
            with np.load(p, allow_pickle=False) as z:
                names = set(z.files)
                missing = [k for k in ("meta", *_ARRAYS) if k not in names]
                if missing:
                    raise EpisodeError(f"{p}: not a safeplan episode: the npz has no "
                                       f"{', '.join(map(repr, missing))} entr{'y' if len(missing) == 1 else 'ies'}")
                d = json.loads(str(z["meta"]))
                for k in _ARRAYS:
                    d[k] = z[k]
        except EpisodeError:
            raise
        except json.JSONDecodeError as exc:
            raise EpisodeError(f"{p}: the npz's 'meta' entry is not valid JSON ({exc.msg})") from None
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise EpisodeError(f"{p}: not a readable npz episode (cut or corrupted: {exc})") from None
        return cls.from_dict(d, source=str(p))
