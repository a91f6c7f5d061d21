"""Reading a sweep file: `load_sweep(path)` / `sweep_from_dict(raw)` check every table and key, expand the
grids and build every distinct scenario once, so a typo fails (`SweepError` naming the file and the key)
before anything runs."""
from __future__ import annotations

import json
import tomllib
from pathlib import Path

from ..errors import SafeplanError
from .grid import expand_grid, grid_axes
from .keys import axis_value, canonical_key, flatten_table
from .spec import ScenarioSource, Sweep, SweepError, content_hash, jsonable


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
            hint = difflib.get_close_matches(str(key), self.known, n=1)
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
    for key, value in flatten_table(table):
        try:
            ck = canonical_key(key)
        except ValueError as exc:
            raise SweepError(f"{path}: {where}.{key}: {exc}") from None
        out.append((ck, axis_value(ck, value)))
    return tuple(out)


def load_sweep(path) -> Sweep:
    """Read, check and expand a sweep file.

    Parameters
    ----------
    path : the sweep file (TOML; the format is in the user guide, docs/guide/sweeps.md).

    Returns
    -------
    Sweep : its scenarios, episodes and identity. Every scenario is built and validated with the overrides of
    every episode; any problem raises `SweepError` naming the file, the key and the problem.
    """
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
        axes_of_grid, only = grid_axes(grid, source, where)
        parsed.append((where, axes_of_grid, only))
        for column, key, _ in axes_of_grid:
            if key not in ("predictor.kind", "planner.kind", "run.seed"):
                axis_columns.setdefault(column, key)
    specs: dict = {}
    for where, axes_of_grid, only in parsed:
        for spec in expand_grid(axes_of_grid, only, sources, global_set, source, where, axis_columns):
            specs.setdefault(spec.episode_id, spec)
    episodes = tuple(specs.values())
    _validate(episodes, sources, source)
    identity = sweep_identity(global_set, sources, parsed)
    return Sweep(source, name, description, sources, episodes, tuple(axis_columns), identity)


def sweep_identity(global_set: tuple, sources: dict, parsed: list) -> dict:
    """The resolved contents of a sweep as {dotted key: value}: the [set] keys, every scenario's source, content
    hash and own keys, and every grid's axes (values after aliases and seeds = N are resolved). Name and
    description are left out: they do not change an episode."""
    ident: dict = {}
    for key, value in global_set:
        ident[f"set.{key}"] = value
    for label, src in sources.items():
        ident[f"scenarios.{label}.source"] = src.source
        ident[f"scenarios.{label}.content"] = content_hash(src.data)
        ident[f"scenarios.{label}.group"] = src.group
        for key, value in src.overrides:
            ident[f"scenarios.{label}.set.{key}"] = value
    for where, axes_of_grid, only in parsed:
        if only is not None:
            ident[f"{where}.scenarios"] = list(only)
        for column, key, values in axes_of_grid:
            ident[f"{where}.{column}"] = [axis_value(key, v) for v in values]
    return jsonable(ident)


def _add_source(sources: dict, src: ScenarioSource, path: str, where: str):
    if src.label in sources:
        raise SweepError(f"{path}: {where}.label: {src.label!r} is used twice (give each scenario its own label)")
    sources[src.label] = src


def _read_scenario_entry(table, path: str, base: Path, i: int) -> ScenarioSource:
    from ..scenario import find_scenario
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
    from .. import recorded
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
    except (TypeError, SafeplanError) as exc:
        raise SweepError(f"{path}: recorded[{i}]: {exc}") from None
    return [ScenarioSource(label=w.label, data=w.data, source=w.key, base=str(base), overrides=overrides,
                           origin=f"{path} recorded[{i}] {w.label}", group=group) for w in windows]


def _validate(episodes, sources: dict, path: str):
    """Build every distinct scenario (and its predictor's options) once; SweepError on the first problem."""
    import inspect

    from ..planners import NLPPlanner, SplinePlanner
    from ..scenario import scenario_from_dict
    from ..simulate import build_predictor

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
            where += " with " + ", ".join(f"{k} = {json.dumps(v, default=str)}" for k, v in spec.overrides)
        _check_kinds(spec.overrides, src.data, where)
        try:
            job = spec.job(sources)
        except ValueError as exc:
            raise SweepError(f"{where}: {exc}") from None
        try:
            scenario = scenario_from_dict(job["data"], source=src.origin or src.source, base=src.base)
            for h in scenario.humans[:1]:
                build_predictor(scenario.predictor, h.model.build(0.0), spec.predictor)
        except ValueError as exc:   # SafeplanError, reach.ReachError and the constructors' own checks
            raise SweepError(f"{where}: {exc}") from None
        except (TypeError, ArithmeticError, LookupError, AttributeError) as exc:
            # a value of the wrong type that the scenario layer did not catch: still name where it came from
            raise SweepError(f"{where}: {type(exc).__name__}: {exc}") from None
        opts = scenario.planner.kwargs(spec.planner)
        unknown = sorted(set(opts) - planner_params[spec.planner])
        if unknown:
            raise SweepError(f"{where}: planner.{spec.planner}.{unknown[0]}: not an option of the {spec.planner} "
                             f"planner (options: {', '.join(sorted(planner_params[spec.planner] - {'self'}))})")


def _check_kinds(overrides, data: dict, where: str):
    """SweepError for a true/false value where the scenario (or the predictor's default) has a number: TOML
    booleans are not numbers, though Python would take them as 1 and 0."""
    from .grid import _default
    from .keys import get_key, parse_key
    for key, value in overrides:
        current = get_key(data, parse_key(key))
        if current is None:
            current = _default(key)
        number = isinstance(current, (int, float)) and not isinstance(current, bool)
        flags = [value] if not isinstance(value, list) else value
        if number and any(isinstance(v, bool) for v in flags):
            raise SweepError(f"{where}: {key}: must be a number, got {json.dumps(value)} (a boolean)")
