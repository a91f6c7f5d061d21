"""Sweeps: one TOML file names scenarios and the axes to vary; every combination is one closed-loop episode.

`load_sweep(path)` reads and checks a sweep file and expands it into `EpisodeSpec`s (every scenario built and
validated up front, so a typo fails before anything runs); `run_sweep(sweep, out)` runs them on a
`concurrent.futures.ProcessPoolExecutor` (default) or on a Dask cluster (`scheduler="tcp://host:8786"`, through
`dask.distributed.Client(address).get_executor()`; dask is imported only then), and appends one CSV row per
episode to `OUT/results.csv` as each finishes (flushed), so an interrupted sweep loses nothing and `resume=True`
skips the episodes already there. Each episode has a stable id: the first 16 hex digits of the SHA-1 of the
scenario's source (the path as written in the sweep file, or a recorded window's key), its overrides and its
seed. `safeplan sweep` (see `add_sweep_parser`) is the command line.

Sweep file format (see sweeps/readme.toml and sweeps/tiny.toml):

    name = "readme"                          # optional, default: the file name
    description = "..."                      # optional

    [set]                                    # optional: scenario keys set in every episode (dotted keys)
    "run.duration" = 15.0
    "predictor.bafrs.cell" = 0.2

    [[scenarios]]                            # scenario files (any number)
    file = "misspecified_goal"               # a shipped scenario's name, or a path relative to this file
    label = "misspecified"                   # optional, default: the scenario's name
    group = "paper"                          # optional, default "scenarios" ("recorded" for [[recorded]])
    set = { "run.duration" = 12.0 }          # optional: keys set for this scenario only

    [[recorded]]                             # windows of the ETH/UCY recordings (see safeplan.recorded)
    scenes = ["biwi_eth", "biwi_hotel"]      # optional, default: all eight
    windows = 2                              # per scene; any other key is a parameter of
    duration = 12.0                          #   safeplan.recorded.window_scenarios
    set = { ... }                            # optional

    [axes]                                   # one grid: the cartesian product of these lists;
    predictor = ["bafrs", "bayes", "frs"]    #   or [[axes]] tables, several grids, their union
    planner = ["nlp", "spline"]
    seeds = 3                                # seed = [0, 1, 2]; or seed = [4, 7]
    delta = [0.1, 0.2]                       # alias of "predictor.bafrs.delta"
    "humans[0].speed" = [0.5, 0.6]           # any scenario key by its dotted path
    scenarios = ["misspecified"]             # optional: only these labels or groups (default: every scenario)

Axis names: predictor (predictor.kind), planner (planner.kind), seed / seeds (run.seed), delta
(predictor.bafrs.delta), gamma (predictor.gamma), duration (run.duration), prior (humans[*].model.prior; a
number p means [p, 1 - p]), or any dotted key: `table.key`, `humans[1].model.sigma`, `humans[*].speed` (every
person). Keys of another kind's options (`predictor.bayes.*` in a BA-FRS episode, `planner.spline.*` with the
NLP planner) cannot change an episode and are dropped from it, so a δ axis crossed with every predictor runs
each Bayesian and FRS episode once.

Results: OUT/results.csv (one row per episode: id, scenario, the axes, seed, status, end reason, the robot's
speed at its first contact, every metric of `safeplan.metrics.METRICS`, the per-look-ahead coverage counts,
wall and CPU time, worker, error), OUT/sweep.toml (a copy of the sweep file), OUT/episodes.json (id ->
scenario, source, overrides, seed), and at the end the summary (`safeplan.summary.write_summary`):
OUT/summary.csv, OUT/summary.md and OUT/figures/. An episode that raises is a row with status "error" and the
message (it counts as done; delete the row to retry it).
"""
from __future__ import annotations

import copy
import csv
import hashlib
import itertools
import json
import math
import os
import re
import socket
import sys
import time
import tomllib
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from .errors import SafeplanError

RESULTS_FILE = "results.csv"
#: Files of ours in an --out folder (removed by --force; anything else there is left alone).
OUTPUT_FILES = (RESULTS_FILE, "sweep.toml", "episodes.json", "summary.csv", "summary.md")
OUTPUT_DIRS = ("figures", "episodes")

#: Short axis names and the scenario key each one sets.
ALIASES = {
    "predictor": "predictor.kind",
    "planner": "planner.kind",
    "seed": "run.seed",
    "delta": "predictor.bafrs.delta",
    "gamma": "predictor.gamma",
    "duration": "run.duration",
    "prior": "humans[*].model.prior",
}
PREDICTOR_KINDS = ("bafrs", "bayes", "frs")
PLANNER_KINDS = ("nlp", "spline")
#: Columns before the axes and after them (the metrics come from safeplan.metrics.METRICS).
ID_COLUMNS = ("episode_id", "scenario", "predictor", "planner")
STATUS_COLUMNS = ("seed", "status", "end_reason", "contact_speed", "n_humans")
TAIL_COLUMNS = ("coverage_lookahead", "wall_time", "cpu_time", "worker", "error")


class SweepError(SafeplanError):
    """A sweep file or output folder that cannot be used; the message names the file, the key and the problem."""


# -- dotted scenario keys -----------------------------------------------------------------------------------

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[(?:\d+|\*)\])*)$")


def parse_key(key: str) -> list:
    """A dotted scenario key as a path: 'humans[0].model.prior' (or 'humans.0.model.prior') ->
    ['humans', 0, 'model', 'prior']; '[*]' (or '.*') stands for every element of a list. ValueError if malformed."""
    if not isinstance(key, str) or not key:
        raise ValueError("a key must be a non-empty string")
    path: list = []
    for part in key.split("."):
        if part.isdigit() or part == "*":
            if not path:
                raise ValueError(f"{key!r} cannot start with an index")
            path.append("*" if part == "*" else int(part))
            continue
        m = _PART.match(part)
        if m is None:
            raise ValueError(f"{part!r} is not a key name (letters, digits, _) with optional [index] or [*]")
        path.append(m.group(1))
        for idx in re.findall(r"\[(\d+|\*)\]", m.group(2)):
            path.append("*" if idx == "*" else int(idx))
    return path


def set_key(data: dict, path: list, value) -> None:
    """Set `value` at `path` inside a scenario dict (missing tables are created; list indices must exist).
    Raises ValueError naming the problem."""
    node = data
    for depth, step in enumerate(path[:-1]):
        nxt = path[depth + 1]
        if step == "*" or isinstance(step, int):
            if not isinstance(node, list):
                raise ValueError(f"{_render(path[:depth])} is not a list (it is {type(node).__name__})")
            items = node if step == "*" else _index(node, step, path[:depth])
            if step == "*":
                if not node:
                    raise ValueError(f"{_render(path[:depth])} is empty")
                for item in items:
                    set_key(item, path[depth + 1:], copy.deepcopy(value))
                return
            node = items
            continue
        if not isinstance(node, dict):
            raise ValueError(f"{_render(path[:depth])} is not a table")
        if step not in node:
            if isinstance(nxt, int) or nxt == "*":
                raise ValueError(f"{_render(path[:depth + 1])} is not in the scenario")
            node[step] = {}
        node = node[step]
    last = path[-1]
    if last == "*":
        if not isinstance(node, list) or not node:
            raise ValueError(f"{_render(path[:-1])} is not a non-empty list")
        for i in range(len(node)):
            node[i] = copy.deepcopy(value)
    elif isinstance(last, int):
        if not isinstance(node, list):
            raise ValueError(f"{_render(path[:-1])} is not a list")
        _index(node, last, path[:-1])
        node[last] = copy.deepcopy(value)
    else:
        if not isinstance(node, dict):
            raise ValueError(f"{_render(path[:-1])} is not a table")
        node[last] = copy.deepcopy(value)


def get_key(data: dict, path: list, default=None):
    """The value at `path` ('*' takes the first element), or `default` when it is not there."""
    node = data
    for step in path:
        if step == "*":
            step = 0
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                return default
        elif not isinstance(node, dict) or step not in node:
            return default
        node = node[step]
    return node


def _index(node: list, i: int, where: list):
    if i >= len(node):
        raise ValueError(f"{_render(where)}[{i}]: out of range, the scenario has {len(node)} of them "
                         f"(indices 0 to {len(node) - 1})")
    return node[i]


def _render(path: list) -> str:
    out = ""
    for step in path:
        out += f"[{step}]" if (isinstance(step, int) or step == "*") else (("." if out else "") + step)
    return out or "top level"


def canonical_key(name: str) -> str:
    """The scenario key an axis or [set] name stands for (aliases resolved, 'humans.0.x' -> 'humans[0].x')."""
    return _render(parse_key(ALIASES.get(name, name)))


def _axis_value(key: str, value):
    """The value actually written into the scenario for `key` (a number p for a 2-hypothesis prior -> [p, 1-p])."""
    if key.endswith("model.prior") and isinstance(value, (int, float)) and not isinstance(value, bool):
        return [float(value), 1.0 - float(value)]
    return value


def _relevant(key: str, predictor: str, planner: str) -> bool:
    """False for the options of a predictor or planner kind the episode does not use."""
    parts = parse_key(key)
    if len(parts) >= 3 and parts[0] == "predictor" and parts[1] in PREDICTOR_KINDS:
        return parts[1] == predictor
    if len(parts) >= 3 and parts[0] == "planner" and parts[1] in PLANNER_KINDS:
        return parts[1] == planner
    return True


# -- the sweep and its episodes ------------------------------------------------------------------------------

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

    def job(self, sources: dict, threads: int = 1, save_dir: str | None = None) -> dict:
        """The picklable work item of `run_episode`: the scenario dict with the overrides applied."""
        src = sources[self.scenario]
        data = copy.deepcopy(src.data)
        for key, value in self.overrides:
            set_key(data, parse_key(key), value)
        set_key(data, ["run", "seed"], self.seed)
        return {"episode_id": self.episode_id, "scenario": self.scenario, "source": self.source, "data": data,
                "base": src.base, "params": dict(self.params), "seed": self.seed, "predictor": self.predictor,
                "planner": self.planner, "threads": int(threads), "save_dir": save_dir}


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep: its file, name, scenarios (label -> ScenarioSource), the episodes, and the axis columns
    of the results table (besides scenario, predictor, planner and seed)."""

    path: str
    name: str
    description: str
    scenarios: dict
    episodes: tuple
    axis_columns: tuple = ()

    @property
    def columns(self) -> list:
        """The results table's columns, in order."""
        from .metrics import METRICS
        return (list(ID_COLUMNS) + list(self.axis_columns) + list(STATUS_COLUMNS) + [m for m, _ in METRICS]
                + list(TAIL_COLUMNS))

    def __len__(self):
        return len(self.episodes)

    def __repr__(self):
        return f"Sweep({self.name!r}, {len(self.scenarios)} scenarios, {len(self.episodes)} episodes)"


def episode_id(source: str, overrides, seed: int) -> str:
    """The stable id of an episode: 16 hex digits of SHA-1 over the scenario source, overrides and seed."""
    text = json.dumps({"scenario": source, "overrides": [[k, v] for k, v in overrides], "seed": int(seed)},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


class _Reader:
    """Pops the keys of one table of a sweep file, with errors that name the file and the key."""

    def __init__(self, data, path: str, where: str):
        if not isinstance(data, dict):
            raise SweepError(f"{path}: {where or 'top level'}: must be a table, got {type(data).__name__}")
        self.data, self.path, self.where = dict(data), path, where
        self.known: list = []

    def fail(self, key: str, problem: str):
        name = f"{self.where}.{key}" if self.where else key
        raise SweepError(f"{self.path}: {name}: {problem}")

    def pop(self, key: str, types, default=None, required: bool = False):
        self.known.append(key)
        if key not in self.data:
            if required:
                self.fail(key, "missing (required)")
            return default
        value = self.data.pop(key)
        if not isinstance(value, types) or isinstance(value, bool) and bool not in _as_tuple(types):
            names = " or ".join(t.__name__ for t in _as_tuple(types))
            self.fail(key, f"must be {names}, got {type(value).__name__} {value!r}"[:200])
        return value

    def done(self):
        import difflib
        for key in self.data:
            hint = difflib.get_close_matches(key, self.known, n=1)
            self.fail(key, "unknown key" + (f"; did you mean {hint[0]!r}?" if hint else
                                            f" (known keys: {', '.join(self.known)})"))


def _as_tuple(types):
    return types if isinstance(types, tuple) else (types,)


def _overrides_table(table, path: str, where: str) -> tuple:
    """((canonical key, value), ...) of a `set` table, keys checked."""
    if table is None:
        return ()
    if not isinstance(table, dict):
        raise SweepError(f"{path}: {where}: must be a table of scenario keys, got {type(table).__name__}")
    out = []
    for key, value in _flatten(table):
        try:
            ck = canonical_key(key)
        except ValueError as exc:
            raise SweepError(f"{path}: {where}.{key}: {exc}") from None
        out.append((ck, _axis_value(ck, value)))
    return tuple(out)


def _flatten(table: dict, prefix: str = ""):
    """Dotted (key, value) pairs of a `set` table; bare dotted TOML keys (run.duration = 1) nest, so undo that."""
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from _flatten(value, name)
        else:
            yield name, value


def load_sweep(path) -> Sweep:
    """Read, check and expand a sweep file (see the module docstring). Every scenario is built and validated
    with the overrides of every episode; any problem raises `SweepError` naming the file, the key and the
    problem."""
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{p}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise SweepError(f"{p}: cannot be read: {exc.strerror or exc}") from None
    return sweep_from_dict(raw, source=str(p), base=p.parent, default_name=p.stem)


def sweep_from_dict(raw: dict, source: str = "<sweep>", base=".", default_name: str = "sweep") -> Sweep:
    """`load_sweep` for a dict in the file's layout; `source` names it in errors, `base` resolves relative paths."""
    base = Path(base)
    top = _Reader(raw, source, "")
    name = top.pop("name", str, default_name)
    description = top.pop("description", str, "")
    global_set = _overrides_table(top.pop("set", dict, {}), source, "set")
    scenario_tables = top.pop("scenarios", list, [])
    recorded_tables = top.pop("recorded", list, [])
    axes = top.pop("axes", (dict, list), None)
    top.done()
    if axes is None:
        top.fail("axes", "missing (required): an [axes] table, or [[axes]] tables, of the axes to vary")

    sources: dict = {}
    for i, table in enumerate(scenario_tables):
        _add_source(sources, _read_scenario_entry(table, source, base, i), source, f"scenarios[{i}]")
    for i, table in enumerate(recorded_tables):
        for src in _read_recorded_entry(table, source, base, i):
            _add_source(sources, src, source, f"recorded[{i}]")
    if not sources:
        raise SweepError(f"{source}: scenarios: the sweep names no scenario (add [[scenarios]] or [[recorded]])")

    grids = [axes] if isinstance(axes, dict) else axes
    if not grids:
        raise SweepError(f"{source}: axes: needs at least one table of axes")
    parsed = []
    axis_columns: dict = {}
    for g, grid in enumerate(grids):
        where = "axes" if isinstance(axes, dict) else f"axes[{g}]"
        grid_axes, only = _grid_axes(grid, source, where)
        parsed.append((where, grid_axes, only))
        for column, key, _ in grid_axes:
            if key not in ("predictor.kind", "planner.kind", "run.seed"):
                axis_columns.setdefault(column, key)
    specs: dict = {}
    for where, grid_axes, only in parsed:
        for spec in _expand_grid(grid_axes, only, sources, global_set, source, where, axis_columns):
            specs.setdefault(spec.episode_id, spec)
    episodes = tuple(specs.values())
    _validate(episodes, sources, source)
    return Sweep(source, name, description, sources, episodes, tuple(axis_columns))


def _add_source(sources: dict, src: ScenarioSource, path: str, where: str):
    if src.label in sources:
        raise SweepError(f"{path}: {where}.label: {src.label!r} is used twice (give each scenario its own label)")
    sources[src.label] = src


def _read_scenario_entry(table, path: str, base: Path, i: int) -> ScenarioSource:
    from .scenario import find_scenario
    r = _Reader(table, path, f"scenarios[{i}]")
    file = r.pop("file", str, required=True)
    label = r.pop("label", str, None)
    group = r.pop("group", str, "scenarios")
    overrides = _overrides_table(r.pop("set", dict, {}), path, f"scenarios[{i}].set")
    r.done()
    candidate = base / file
    try:
        scenario_path = candidate if candidate.is_file() else find_scenario(file)
    except SafeplanError as exc:
        r.fail("file", f"{file!r} is neither a file next to the sweep nor a shipped scenario ({exc})")
    try:
        with open(scenario_path, "rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        r.fail("file", f"{scenario_path}: not valid TOML: {exc}")
    except OSError as exc:
        r.fail("file", f"{scenario_path}: cannot be read: {exc}")
    label = label or data.get("name") or Path(scenario_path).stem
    return ScenarioSource(label=str(label), data=data, source=file, base=str(Path(scenario_path).parent),
                          overrides=overrides, origin=str(scenario_path), group=group)


def _read_recorded_entry(table, path: str, base: Path, i: int) -> list:
    from . import recorded
    if not isinstance(table, dict):
        raise SweepError(f"{path}: recorded[{i}]: must be a table, got {type(table).__name__}")
    params = dict(table)
    overrides = _overrides_table(params.pop("set", {}), path, f"recorded[{i}].set")
    group = params.pop("group", "recorded")
    if not isinstance(group, str):
        raise SweepError(f"{path}: recorded[{i}].group: must be a string, got {group!r}")
    if "data" in params and isinstance(params["data"], str) and not Path(params["data"]).is_absolute():
        params["data"] = str((base / params["data"]).resolve())
    try:
        windows = recorded.window_scenarios(**params)
    except TypeError as exc:
        raise SweepError(f"{path}: recorded[{i}]: {exc}") from None
    except SafeplanError as exc:
        raise SweepError(f"{path}: recorded[{i}]: {exc}") from None
    return [ScenarioSource(label=w.label, data=w.data, source=w.key, base=str(base), overrides=overrides,
                           origin=f"{path} recorded[{i}] {w.label}", group=group) for w in windows]


def _grid_axes(grid, path: str, where: str):
    """[(column name, canonical key, values), ...] of one [axes] table, and its scenario filter (or None)."""
    if not isinstance(grid, dict):
        raise SweepError(f"{path}: {where}: must be a table of axes, got {type(grid).__name__}")
    grid = dict(grid)
    only = grid.pop("scenarios", None)
    if only is not None and (not isinstance(only, list) or not all(isinstance(s, str) for s in only) or not only):
        raise SweepError(f"{path}: {where}.scenarios: must be a non-empty list of scenario labels, got {only!r}")
    if "seeds" in grid:
        n = grid.pop("seeds")
        if "seed" in grid:
            raise SweepError(f"{path}: {where}.seeds: give seeds = N or seed = [...], not both")
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SweepError(f"{path}: {where}.seeds: must be a positive number of seeds, got {n!r}")
        grid["seed"] = list(range(n))
    axes = []
    for name, values in _flatten(grid):
        if not isinstance(values, list) or not values:
            raise SweepError(f"{path}: {where}.{name}: an axis must be a non-empty list of values, got {values!r}")
        try:
            key = canonical_key(name)
        except ValueError as exc:
            raise SweepError(f"{path}: {where}.{name}: {exc}") from None
        if key == "predictor.kind":
            bad = [v for v in values if v not in PREDICTOR_KINDS]
            if bad:
                raise SweepError(f"{path}: {where}.{name}: {bad[0]!r} is not one of {PREDICTOR_KINDS}")
        if key == "planner.kind":
            bad = [v for v in values if v not in PLANNER_KINDS]
            if bad:
                raise SweepError(f"{path}: {where}.{name}: {bad[0]!r} is not one of {PLANNER_KINDS}")
        if key == "run.seed":
            bad = [v for v in values if isinstance(v, bool) or not isinstance(v, int) or v < 0]
            if bad:
                raise SweepError(f"{path}: {where}.{name}: seeds must be non-negative integers, got {bad[0]!r}")
        if len(set(json.dumps(v, sort_keys=True) for v in values)) != len(values):
            raise SweepError(f"{path}: {where}.{name}: the same value appears twice in {values!r}")
        column = name if name in ALIASES else key
        axes.append((column, key, values))
    keys = [k for _, k, _ in axes]
    for k in keys:
        if keys.count(k) > 1:
            raise SweepError(f"{path}: {where}: the scenario key {k!r} is set by two axes")
    return axes, only


def _expand_grid(axes, only, sources: dict, global_set: tuple, path: str, where: str, axis_columns: dict):
    """The EpisodeSpecs of one [axes] table; their params hold the effective value of every axis column of the
    sweep (None where it does not apply: another kind's options)."""
    labels = list(sources)
    if only is not None:
        groups = {src.group for src in sources.values()}
        missing = [s for s in only if s not in sources and s not in groups]
        if missing:
            raise SweepError(f"{path}: {where}.scenarios: no scenario labelled {missing[0]!r} and no group of that "
                             f"name (labels: {', '.join(labels)}; groups: {', '.join(sorted(groups))})")
        labels = [s for s in labels if s in only or sources[s].group in only]
    for label in labels:
        src = sources[label]
        for combo in itertools.product(*[values for _, _, values in axes]):
            assigned = dict(global_set)
            assigned.update(dict(src.overrides))
            for (column, key, _), value in zip(axes, combo):
                assigned[key] = _axis_value(key, value)
            seed = assigned.pop("run.seed", None)
            if seed is None:
                seed = get_key(src.data, ["run", "seed"], 0)
            predictor = assigned.get("predictor.kind", get_key(src.data, ["predictor", "kind"], "bafrs"))
            planner = assigned.get("planner.kind", get_key(src.data, ["planner", "kind"], "nlp"))
            overrides = tuple(sorted((k, v) for k, v in assigned.items() if _relevant(k, predictor, planner)
                                     and not _already(src.data, k, v)))
            shown = {column: _effective(src.data, dict(overrides), key, column, predictor, planner)
                     for column, key in axis_columns.items()}
            eid = episode_id(src.source, overrides, seed)
            yield EpisodeSpec(eid, label, src.source, overrides, int(seed), shown, str(predictor), str(planner))


def _already(data: dict, key: str, value) -> bool:
    """Whether the scenario already has `value` at `key` (every element for a '*' key): such an override changes
    nothing, so it is dropped and the episode keeps one id however it is reached."""
    values = _values_at(data, parse_key(key))
    return bool(values) and all(v == value for v in values)


def _values_at(node, path: list) -> list | None:
    """Every value at `path` ('*' expanded), or None when some branch does not have it."""
    if not path:
        return [node]
    step, rest = path[0], path[1:]
    if step == "*":
        if not isinstance(node, list) or not node:
            return None
        out = []
        for item in node:
            sub = _values_at(item, rest)
            if sub is None:
                return None
            out += sub
        return out
    if isinstance(step, int):
        if not isinstance(node, list) or step >= len(node):
            return None
        return _values_at(node[step], rest)
    if not isinstance(node, dict) or step not in node:
        return None
    return _values_at(node[step], rest)


def _effective(data: dict, overrides: dict, key: str, column: str, predictor: str, planner: str):
    """The value of scenario `key` in an episode (its override, else the scenario's, else the predictor's
    default), None where it does not apply; a 2-hypothesis prior is shown as its first probability."""
    if not _relevant(key, predictor, planner):
        return None
    if key in overrides:
        value = overrides[key]
    else:
        value = get_key(data, parse_key(key))
        if value is None:
            value = _default(key)
    if key.endswith("model.prior") and isinstance(value, list) and len(value) == 2:
        return value[0]
    return value


def _default(key: str):
    """The closed loop's default for a predictor option the scenario does not set (None if unknown)."""
    parts = parse_key(key)
    if len(parts) == 3 and parts[0] == "predictor" and parts[1] in PREDICTOR_KINDS:
        from .simulate import PREDICTOR_DEFAULTS
        return PREDICTOR_DEFAULTS.get(parts[1], {}).get(parts[2])
    return None


def _validate(episodes, sources: dict, path: str):
    """Build every distinct scenario (and its predictor's options) once; SweepError on the first problem."""
    import inspect

    import reach
    from .planners import NLPPlanner, SplinePlanner
    from .scenario import scenario_from_dict
    from .simulate import build_predictor

    planner_params = {"nlp": set(inspect.signature(NLPPlanner).parameters),
                      "spline": set(inspect.signature(SplinePlanner).parameters)}
    seen = set()
    for spec in episodes:
        src = sources[spec.scenario]
        key = json.dumps([spec.scenario, [list(o) for o in spec.overrides]], sort_keys=True, default=str)
        if key in seen:
            continue
        seen.add(key)
        where = f"{path}: scenario {spec.scenario!r} ({src.origin})"
        if spec.overrides:
            where += " with " + ", ".join(f"{k} = {json.dumps(v)}" for k, v in spec.overrides)
        try:
            job = spec.job(sources)
        except ValueError as exc:
            raise SweepError(f"{where}: {exc}") from None
        try:
            scenario = scenario_from_dict(job["data"], source=src.origin or src.source, base=src.base)
            for h in scenario.humans[:1]:
                build_predictor(scenario.predictor, h.model.build(0.0), spec.predictor)
        except (SafeplanError, reach.ReachError) as exc:
            raise SweepError(f"{where}: {exc}") from None
        except ValueError as exc:   # pragma: no cover - a constructor's own check
            raise SweepError(f"{where}: {exc}") from None
        opts = scenario.planner.kwargs(spec.planner)
        unknown = sorted(set(opts) - planner_params[spec.planner])
        if unknown:
            raise SweepError(f"{where}: planner.{spec.planner}.{unknown[0]}: not an option of the {spec.planner} "
                             f"planner (options: {', '.join(sorted(planner_params[spec.planner] - {'self'}))})")


# -- one episode (runs in a worker) -------------------------------------------------------------------------------

def run_episode(job: dict) -> dict:
    """Run one episode of a sweep and return its results row (a dict of the `Sweep.columns` it knows).

    `job` comes from `EpisodeSpec.job`. Numba uses `job["threads"]` threads. An exception inside the episode
    gives a row with status "error" and the message instead of raising.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    _limit_threads(job.get("threads", 1))
    row = {"episode_id": job["episode_id"], "scenario": job["scenario"], "predictor": job["predictor"],
           "planner": job["planner"], "seed": job["seed"], **job["params"],
           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        import warnings

        from .metrics import METRICS, compute_metrics, coverage_pairs
        from .scenario import scenario_from_dict
        from .simulate import simulate
        scenario = scenario_from_dict(job["data"], source=job["source"], base=job["base"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            episode = simulate(scenario, predictor=job["predictor"], planner=job["planner"])
        metrics = compute_metrics(episode)
        row.update({m: metrics.get(m) for m, _ in METRICS})
        row.update(status="ok", end_reason=episode.outcome.get("end_reason"), n_humans=len(scenario.humans),
                   contact_speed=_contact_speed(episode),
                   coverage_lookahead=json.dumps(_coverage_by_lookahead(coverage_pairs(episode))))
        if job.get("save_dir"):
            Path(job["save_dir"]).mkdir(parents=True, exist_ok=True)
            episode.save(Path(job["save_dir"]) / f"{job['episode_id']}.npz")
    except Exception as exc:  # noqa: BLE001 - one broken episode must not end the sweep
        row.update(status="error", error=f"{type(exc).__name__}: {exc}"[:500])
    row["wall_time"] = time.perf_counter() - t0
    row["cpu_time"] = time.process_time() - c0
    for k, v in row.items():
        if isinstance(v, (list, dict)):
            row[k] = json.dumps(v)
    return row


def _contact_speed(episode) -> float | None:
    """The robot's speed (m/s) at its first contact with a person, None without contact (near 0: a person
    walked into a robot that had stopped, which a replayed person, who does not react, may well do)."""
    import numpy as np
    contacts = episode.outcome.get("collisions") or []
    if not contacts:
        return None
    t = min(float(c["time"]) for c in contacts)
    j = max(0, min(len(episode.controls) - 1, int(np.searchsorted(episode.times, t, side="right")) - 1))
    return float(episode.controls[j, 0]) if len(episode.controls) else 0.0


def _coverage_by_lookahead(pairs) -> dict:
    """{look-ahead (s, 2 decimals): [inside, total]} from metrics.coverage_pairs rows (t_k, i, tau, inside, ...)."""
    out: dict = {}
    for t_k, _, tau, inside, *_ in pairs:
        key = f"{tau - t_k:.2f}"
        cell = out.setdefault(key, [0, 0])
        cell[0] += int(bool(inside))
        cell[1] += 1
    return dict(sorted(out.items(), key=lambda kv: float(kv[0])))


def _limit_threads(n: int):
    """Numba's thread count for this process (or Dask worker thread), at most its configured maximum."""
    try:
        import numba
        numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    except Exception:  # noqa: BLE001 - numba missing or no threading layer: nothing to limit
        pass


def _init_local_worker(threads: int):
    """Initializer of the local pool's worker processes."""
    _limit_threads(threads)


@contextmanager
def thread_env(threads: int):
    """A context in which processes started (the local pool's spawned workers, a dask LocalCluster's) get
    OMP/OpenBLAS/MKL/Numba limited to `threads` threads: several threaded libraries in each of several workers
    only contend (OpenBLAS threads even spin), and one episode per core is the fastest here."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
    old = {k: os.environ.get(k) for k in names}
    for k in names:
        os.environ[k] = str(threads)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# -- the results table ---------------------------------------------------------------------------------------

def read_done(results: Path, columns: list) -> set:
    """Episode ids already in a results CSV (a last line cut short by a kill is dropped from the file)."""
    if not results.exists() or results.stat().st_size == 0:
        return set()
    text = results.read_bytes()
    if not text.endswith(b"\n"):
        cut = text.rfind(b"\n") + 1
        with open(results, "r+b") as f:
            f.truncate(cut)
    with open(results, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != columns:
            raise SweepError(f"{results}: its columns differ from this sweep's (it was written by another sweep "
                             f"file); choose another --out, or --force to start again")
        return {row["episode_id"] for row in reader if row.get("episode_id")}


class _RowWriter:
    """Appends rows to the results CSV, one flushed line at a time."""

    def __init__(self, path: Path, columns: list):
        new = not path.exists() or path.stat().st_size == 0
        self.file = open(path, "a", newline="")
        self.writer = csv.DictWriter(self.file, fieldnames=columns, extrasaction="ignore")
        if new:
            self.writer.writeheader()
            self.file.flush()

    def write(self, row: dict):
        self.writer.writerow({k: _cell(v) for k, v in row.items()})
        self.file.flush()

    def close(self):
        self.file.close()


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
    return v


# -- running ---------------------------------------------------------------------------------------------------

@dataclass
class SweepRun:
    """What `run_sweep` did: the output folder, episodes run / skipped (already done) / failed, wall time (s)."""

    out: Path
    total: int
    ran: int = 0
    skipped: int = 0
    errors: int = 0
    wall_time: float = 0.0
    interrupted: bool = False
    rows: list = field(default_factory=list)

    @property
    def episodes_per_minute(self) -> float:
        return 60.0 * self.ran / self.wall_time if self.wall_time > 0 else float("nan")


def prepare_out(out, resume: bool = False, force: bool = False) -> Path:
    """The output folder, created if needed. A non-empty folder needs resume (keep its rows) or force (remove
    our files there); otherwise SweepError: a user's results are never overwritten."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"{out}: --out must be a folder, and this is a file")
    if out.is_dir() and any(out.iterdir()) and not (resume or force):
        raise SweepError(f"{out}: --out is not empty; add --resume to continue that sweep, or --force to replace "
                         f"its results (or choose an empty folder)")
    if force and not resume and out.is_dir():
        import shutil
        for name in OUTPUT_FILES:
            (out / name).unlink(missing_ok=True)
        for name in OUTPUT_DIRS:
            shutil.rmtree(out / name, ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)
    return out


def run_sweep(sweep: Sweep, out, workers: int | None = None, scheduler: str | None = None, resume: bool = False,
              force: bool = False, progress: bool = True, threads: int | None = None, save_episodes: bool = False,
              summary: bool = True, limit: int | None = None) -> SweepRun:
    """Run a sweep's episodes not yet in OUT/results.csv and write their rows as they finish (see the module
    docstring).

    workers: local worker processes (default os.cpu_count()); scheduler: a Dask scheduler address instead of the
    local pool ("tcp://host:8786"), or a `distributed.Client` object; threads: Numba threads per episode
    (default 1: one episode per core; the kernels are small and threads only contend); save_episodes: also
    write OUT/episodes/<id>.npz (on a cluster the folder must be shared); summary: write the summary tables and
    figures at the end; limit: run at most this many of the missing episodes (for trials).
    """
    out = prepare_out(out, resume=resume, force=force)
    results = out / RESULTS_FILE
    columns = sweep.columns
    done = read_done(results, columns) if resume else set()
    todo = [e for e in sweep.episodes if e.episode_id not in done]
    todo.sort(key=_cost_rank)
    if limit is not None:
        todo = todo[:max(0, int(limit))]
    run = SweepRun(out=out, total=len(sweep.episodes), skipped=len(done & {e.episode_id for e in sweep.episodes}))
    save_dir = str((out / "episodes").resolve()) if save_episodes else None
    t0 = time.perf_counter()
    bar = writer = None
    try:
        if not todo:
            _write_manifest(sweep, out)
        else:
            # connect first: a scheduler that cannot be reached leaves the output folder as it was
            with _executor(workers, scheduler, threads) as (executor, n_threads):
                _write_manifest(sweep, out)
                writer = _RowWriter(results, columns)
                if progress:
                    from tqdm.auto import tqdm
                    bar = tqdm(total=len(todo), desc=f"sweep {sweep.name}", unit="episode", smoothing=0.1)
                _drain(executor, [e.job(sweep.scenarios, n_threads, save_dir) for e in todo], writer, run, bar)
    except KeyboardInterrupt:
        run.interrupted = True
    except BrokenExecutor as exc:
        raise SweepError(f"a worker process died ({exc}); the {run.ran} rows written so far are kept in {results}: "
                         f"run again with --resume to finish") from None
    finally:
        if writer is not None:
            writer.close()
        if bar is not None:
            bar.close()
        run.wall_time = time.perf_counter() - t0
    if summary and not run.interrupted:
        from .summary import write_summary
        write_summary(out)
    return run


def _cost_rank(spec: EpisodeSpec):
    """The order episodes are submitted in: the slow BA-FRS ones first, so the pool does not end on one of them."""
    return {"bafrs": 0, "bayes": 1, "frs": 2}.get(spec.predictor, 3)


def _drain(executor, jobs: list, writer: _RowWriter, run: SweepRun, bar):
    """Submit every job, write each row as its future completes."""
    pending = {executor.submit(run_episode, job) for job in jobs}
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                row = fut.result()   # run_episode catches episode errors; this raises only if the worker died
                writer.write(row)
                run.ran += 1
                run.errors += row.get("status") != "ok"
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(errors=run.errors, refresh=False)
    except BaseException:
        for fut in pending:
            fut.cancel()
        raise


@contextmanager
def _executor(workers: int | None, scheduler, threads: int | None):
    """(a concurrent.futures executor, Numba threads per episode): a local spawn-context process pool, or
    the executor of a dask.distributed Client connected to `scheduler`."""
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError:
            raise SweepError("--scheduler needs dask.distributed: pip install 'safeplan[cluster]'") from None
        own = not hasattr(scheduler, "get_executor")
        try:
            client = Client(scheduler, timeout="20s") if own else scheduler
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"--scheduler {scheduler}: cannot connect to the Dask scheduler ({exc})") from None
        try:
            yield client.get_executor(), int(threads or 1)
        finally:
            if own:
                client.close()
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    cpus = os.cpu_count() or 1
    n = int(workers or cpus)
    if n < 1:
        raise SweepError(f"--workers must be at least 1, got {workers}")
    n_threads = int(threads or 1)
    with thread_env(n_threads):
        pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_init_local_worker, initargs=(n_threads,))
        try:
            yield pool, n_threads
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        else:
            pool.shutdown(wait=True)


def _write_manifest(sweep: Sweep, out: Path):
    """OUT/sweep.toml (a copy of the sweep file) and OUT/episodes.json (what every id stands for)."""
    src = Path(sweep.path)
    if src.is_file():
        (out / "sweep.toml").write_bytes(src.read_bytes())
    manifest = {"sweep": sweep.name, "source": sweep.path, "columns": sweep.columns,
                "axis_columns": list(sweep.axis_columns),
                "episodes": {e.episode_id: {"scenario": e.scenario, "source": e.source, "seed": e.seed,
                                            "predictor": e.predictor, "planner": e.planner,
                                            "overrides": [list(o) for o in e.overrides], "params": e.params}
                             for e in sweep.episodes}}
    (out / "episodes.json").write_text(json.dumps(manifest, indent=1, default=str))


# -- the command line ---------------------------------------------------------------------------------------

def add_sweep_parser(subparsers):
    """Add `safeplan sweep SWEEP.toml --out DIR [--workers N] [--scheduler ADDRESS] [--resume] [--force]`."""
    p = subparsers.add_parser(
        "sweep", help="run every combination of a sweep file (scenarios x predictors x planners x ...)",
        description="Run a sweep: every combination of the scenarios and axes in SWEEP.toml is one closed-loop "
                    "episode. Rows are appended to DIR/results.csv as episodes finish; at the end DIR/summary.md, "
                    "DIR/summary.csv and DIR/figures/ hold the per-group means with 95 % confidence intervals and "
                    "the plots against delta and prior. See the README, section 'Sweeps', for the file format.")
    p.add_argument("sweep_file", metavar="SWEEP.toml", help="the sweep file (e.g. sweeps/tiny.toml)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (must be empty, unless --resume or "
                   "--force)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: the number of cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster instead (tcp://host:8786; needs safeplan[cluster])")
    p.add_argument("--threads", type=int, default=None, metavar="T",
                   help="Numba threads per episode (default 1: one episode per core)")
    p.add_argument("--resume", action="store_true", help="keep DIR's rows and run only the missing episodes")
    p.add_argument("--force", action="store_true", help="replace the results already in DIR")
    p.add_argument("--save-episodes", action="store_true", help="also save every episode log as "
                   "DIR/episodes/<id>.npz")
    p.add_argument("--limit", type=int, default=None, metavar="K", help="run at most K of the missing episodes")
    p.add_argument("--dry-run", action="store_true", help="check the sweep file and list its episodes; run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=sweep_command, handler=sweep_command)
    return p


def sweep_command(args) -> int:
    """The handler of `safeplan sweep` (see add_sweep_parser); returns the exit code."""
    try:
        sweep = load_sweep(args.sweep_file)
        if args.dry_run:
            print(f"{sweep.path}: {len(sweep)} episodes over {len(sweep.scenarios)} scenarios")
            for e in sweep.episodes:
                shown = ", ".join(f"{k}={json.dumps(v)}" for k, v in e.params.items() if v is not None)
                print(f"  {e.episode_id}  {e.scenario}  {e.predictor}+{e.planner}  seed {e.seed}  {shown}")
            return 0
        run = run_sweep(sweep, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                        force=args.force, progress=not args.no_progress, threads=args.threads,
                        save_episodes=args.save_episodes, limit=args.limit)
    except SafeplanError as exc:
        print(f"safeplan sweep: {exc}", file=sys.stderr)
        return 2
    where = run.out / RESULTS_FILE
    if run.interrupted:
        print(f"interrupted: {run.ran} episodes written to {where}; run again with --resume to finish",
              file=sys.stderr)
        return 130
    rate = f", {run.episodes_per_minute:.1f} episodes/min" if run.ran else ""
    print(f"{sweep.name}: {run.ran} episodes run ({run.errors} errors), {run.skipped} already done, "
          f"{run.wall_time:.0f} s{rate}; results in {where}, summary in {run.out / 'summary.md'}")
    return 1 if run.errors else 0


def main(argv=None) -> int:
    """`python -m safeplan.sweep SWEEP.toml --out DIR ...`: the same as `safeplan sweep`."""
    import argparse
    parser = argparse.ArgumentParser(prog="python -m safeplan.sweep")
    sub = parser.add_subparsers(dest="command", required=True)
    add_sweep_parser(sub)
    args = parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)])
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
