"""Grid expansion: one [axes] table -> the cartesian product of its lists, one `EpisodeSpec` per combination
and scenario. Options of a predictor or planner kind an episode does not use, and overrides equal to the
scenario's own value, are dropped, so an episode has one id however a grid reaches it."""
from __future__ import annotations

import itertools
import json

from .keys import (ALIASES, PLANNER_KINDS, PREDICTOR_KINDS, axis_value, canonical_key, flatten_table, get_key,
                   parse_key, relevant)
from .spec import EpisodeSpec, SweepError, episode_id


def grid_axes(grid, path: str, where: str):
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
    for name, values in flatten_table(grid):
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
        if len(set(json.dumps(v, sort_keys=True, default=str) for v in values)) != len(values):
            raise SweepError(f"{path}: {where}.{name}: the same value appears twice in {values!r}")
        column = name if name in ALIASES else key
        axes.append((column, key, values))
    keys = [k for _, k, _ in axes]
    for k in keys:
        if keys.count(k) > 1:
            raise SweepError(f"{path}: {where}: the scenario key {k!r} is set by two axes")
    return axes, only


def expand_grid(axes, only, sources: dict, global_set: tuple, path: str, where: str, axis_columns: dict):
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
                assigned[key] = axis_value(key, value)
            seed = assigned.pop("run.seed", None)
            if seed is None:
                seed = get_key(src.data, ["run", "seed"], 0)
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise SweepError(f"{path}: scenario {label!r}: run.seed: must be a non-negative integer, "
                                 f"got {seed!r}")
            predictor = assigned.get("predictor.kind", get_key(src.data, ["predictor", "kind"], "bafrs"))
            planner = assigned.get("planner.kind", get_key(src.data, ["planner", "kind"], "nlp"))
            overrides = tuple(sorted((k, v) for k, v in assigned.items() if relevant(k, predictor, planner)
                                     and not _already(src.data, k, v)))
            shown = {column: _effective(src.data, dict(overrides), key, predictor, planner)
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


def _effective(data: dict, overrides: dict, key: str, predictor: str, planner: str):
    """The value of scenario `key` in an episode (its override, else the scenario's, else the predictor's
    default), None where it does not apply; a 2-hypothesis prior is shown as its first probability."""
    if not relevant(key, predictor, planner):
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
        from ..simulate import PREDICTOR_DEFAULTS
        return PREDICTOR_DEFAULTS.get(parts[1], {}).get(parts[2])
    return None
