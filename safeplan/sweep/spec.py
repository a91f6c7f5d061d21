"""What a sweep is: its scenarios, its episodes (each with a stable id) and its identity.

`Sweep` is what `load_sweep` returns; `EpisodeSpec.job` is the picklable work item a worker runs;
`Sweep.identity` is the sweep's resolved contents as a flat {key: value} dict, stored in the output folder so
that `--resume` refuses a different sweep (`identity_differences` says which keys differ).
"""
from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass, field

from ..errors import ConfigError
from .keys import parse_key, set_key

#: Columns before the axes and after them (the metrics come from safeplan.metrics.METRICS).
ID_COLUMNS = ("episode_id", "scenario", "predictor", "planner")
STATUS_COLUMNS = ("seed", "status", "end_reason", "contact_speed", "n_humans")
TAIL_COLUMNS = ("coverage_lookahead", "wall_time", "cpu_time", "worker", "error")


class SweepError(ConfigError):
    """A sweep file, option or output folder that cannot be used; the message names the file, the key and the
    problem."""


@dataclass(frozen=True)
class ScenarioSource:
    """One scenario of a sweep: its label, the raw TOML dict (file layout), where it came from (`source`: the
    path as written in the sweep file, or a recorded window's key), the folder its relative files are read
    from, and its own overrides ((key, value), ...)."""

    label: str
    data: dict
    source: str
    base: str
    overrides: tuple = ()
    origin: str = ""           # the file shown in error messages
    group: str = "scenarios"   # what an [axes] table's `scenarios` filter can name instead of the label


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of a sweep: the scenario label and source, the overrides applied to it in order (sorted by
    key, seed excluded), the seed, the axis values shown in the results table, and the id."""

    episode_id: str
    scenario: str
    source: str
    overrides: tuple
    seed: int
    params: dict
    predictor: str
    planner: str

    def job(self, sources: dict, threads: int = 1, save_dir: str | None = None,
            keep_episode: bool = False) -> dict:
        """The picklable work item of `run_episode`: the scenario dict with the overrides applied.

        keep_episode: the row also carries the episode as `Episode.to_dict()` (key "_episode"; never written to
        a table)."""
        src = sources[self.scenario]
        data = copy.deepcopy(src.data)
        for key, value in self.overrides:
            set_key(data, parse_key(key), value)
        set_key(data, ["run", "seed"], self.seed)
        return {"episode_id": self.episode_id, "scenario": self.scenario, "source": self.source, "data": data,
                "base": src.base, "params": dict(self.params), "seed": self.seed, "predictor": self.predictor,
                "planner": self.planner, "threads": int(threads), "save_dir": save_dir,
                "keep_episode": bool(keep_episode)}


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep, as `load_sweep` returns it; ``len(sweep)`` is its number of episodes.

    Parameters
    ----------
    path : str
        The sweep file.
    name : str
        Sweep name.
    description : str
        Free text.
    scenarios : dict
        Scenario label -> `ScenarioSource`.
    episodes : tuple of EpisodeSpec
        Every episode, each with its stable id.
    axis_columns : tuple of str
        The axis columns of the results table (besides scenario, predictor, planner and seed).
    identity : dict
        What makes two sweeps the same for `resume` (see the `safeplan.sweep` package docstring).
    """

    path: str
    name: str
    description: str
    scenarios: dict
    episodes: tuple
    axis_columns: tuple = ()
    identity: dict = field(default_factory=dict, compare=False)

    @property
    def columns(self) -> list:
        """The results table's columns, in order."""
        from ..metrics import METRICS
        return (list(ID_COLUMNS) + list(self.axis_columns) + list(STATUS_COLUMNS) + [m for m, _ in METRICS]
                + list(TAIL_COLUMNS))

    def __len__(self):
        return len(self.episodes)

    def __repr__(self):
        return f"Sweep({self.name!r}, {len(self.scenarios)} scenarios, {len(self.episodes)} episodes)"


def episode_id(source: str, overrides, seed: int) -> str:
    """The stable id of an episode.

    Parameters
    ----------
    source : str
        The scenario's source: the path as written in the sweep file, or a recorded window's key.
    overrides : iterable of (str, object)
        The (dotted key, value) overrides applied to the scenario, in order.
    seed : int
        The episode's seed.

    Returns
    -------
    str
        16 hex digits of SHA-1 over the canonical JSON of the source, overrides and seed.
    """
    text = json.dumps({"scenario": source, "overrides": [[k, v] for k, v in overrides], "seed": int(seed)},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def jsonable(value):
    """`value` as plain JSON data (TOML dates and other leaves as strings), so identities compare after a
    round trip through the manifest."""
    return json.loads(json.dumps(value, sort_keys=True, default=str))


def content_hash(data) -> str:
    """12 hex digits of SHA-1 over a scenario dict's canonical JSON: changes when the scenario's content does."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def identity_differences(mine: dict, theirs: dict, limit: int = 8) -> list:
    """['key: A here, B in the folder', ...] for every key whose value differs between two identities."""
    out = []
    for key in sorted(set(mine) | set(theirs)):
        a, b = mine.get(key, "(not set)"), theirs.get(key, "(not set)")
        if a != b:
            out.append(f"{key}: {json.dumps(a)} in this sweep, {json.dumps(b)} in the folder's")
    if len(out) > limit:
        out = out[:limit] + [f"... and {len(out) - limit} more"]
    return out
