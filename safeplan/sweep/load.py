"""Reading a sweep file: `load_sweep(path)` / `sweep_from_dict(raw)` check every table and key, expand the
grids and build every distinct scenario once, so a typo fails (`SweepError` naming the file and the key)
before anything runs."""
from __future__ import annotations

import json
from pathlib import Path

from ..config import Table, describe, read_toml
from ..errors import SafeplanError
from .grid import expand_grid, grid_axes
from .keys import axis_value, canonical_key, flatten_table, get_key, parse_key
from .spec import ScenarioSource, Sweep, SweepError, content_hash, jsonable


def _table(data, path: str, where: str) -> Table:
    """One table of a sweep file, read with the shared configuration reader (errors are `SweepError`)."""
    return Table(data, path, where, error=SweepError)


def _take_table(reader: Table, name: str) -> dict:
    """Pop key `name` of `reader`, which must be a table ({} when absent)."""
    value = reader.take(name, "any", {})
    if not isinstance(value, dict):
        reader.fail(name, f"must be a table, got {describe(value)}")
    return value


def _take_list(reader: Table, name: str) -> list:
    """Pop key `name` of `reader`, which must be an array of tables ([] when absent)."""
    value = reader.take(name, "any", [])
    if not isinstance(value, list):
        reader.fail(name, f"must be an array of tables ([[{reader.key(name)}]]), got {describe(value)}")
    return value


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


#: The shipped sweeps: `safeplan/sweeps/` inside the installed package (in a checkout the top-level `sweeps/`
#: is a link to it).
SWEEP_DIR = Path(__file__).resolve().parents[1] / "sweeps"


def list_sweeps() -> list:
    """The names of the shipped sweeps (the files in `SWEEP_DIR`, without .toml), sorted."""
    return sorted(p.stem for p in SWEEP_DIR.glob("*.toml"))


def find_sweep(name_or_path) -> Path:
    """A sweep file: an existing path, or the name of a shipped sweep (with or without .toml) in `SWEEP_DIR`.

    Raises `SweepError` when there is neither (listing the shipped sweeps)."""
    p = Path(name_or_path)
    if p.exists():
        return p
    for cand in (SWEEP_DIR / p.name, SWEEP_DIR / (p.name + ".toml")):
        if p.parent == Path(".") and cand.is_file():
            return cand
    raise SweepError(f"{p}: no such sweep file (shipped sweeps, usable by name: "
                     f"{', '.join(list_sweeps()) or 'none found'})")


def load_sweep(path) -> Sweep:
    """Read, check and expand a sweep file.

    Every scenario is built and validated with the overrides of every episode before anything runs.

    Parameters
    ----------
    path : str or os.PathLike
        The sweep file (TOML; the format is in the user guide, docs/guide/sweeps.md), or the name of a
        shipped sweep ("tiny", "readme"; see `find_sweep`).

    Returns
    -------
    Sweep
        Its scenarios, episodes and identity.

    Raises
    ------
    SweepError
        For any problem, naming the file, the key and the problem.
    """
    p = find_sweep(path)
    raw = read_toml(p, SweepError, "sweep")
    return sweep_from_dict(raw, source=str(p), base=p.parent, default_name=p.stem)


def sweep_from_dict(raw: dict, source: str = "<sweep>", base=".", default_name: str = "sweep") -> Sweep:
    """`load_sweep` for a dict in the file's layout; `source` names it in errors, `base` resolves relative paths."""
    base = Path(base)
    top = _table(raw, source, "")
    name = top.take("name", "str", default_name)
    description = top.take("description", "str", "")
    global_set = _overrides_table(_take_table(top, "set"), source, "set")
    scenario_tables = _take_list(top, "scenarios")
    recorded_tables = _take_list(top, "recorded")
    axes = top.take("axes", "any", None)
    top.done()
    if axes is not None and not isinstance(axes, (dict, list)):
        top.fail("axes", f"must be an [axes] table or [[axes]] tables, got {describe(axes)}")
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
    r = _table(table, path, f"scenarios[{i}]")
    file = r.take("file", "str")
    label = r.take("label", "str", None)
    group = r.take("group", "str", "scenarios")
    overrides = _overrides_table(_take_table(r, "set"), path, f"scenarios[{i}].set")
    r.done()
    candidate = base / file
    try:
        scenario_path = candidate if candidate.is_file() else find_scenario(file)
    except SafeplanError as exc:
        r.fail("file", f"{file!r} is neither a file next to the sweep nor a shipped scenario ({exc})")
    try:
        data = read_toml(scenario_path, SweepError, "scenario")
    except SweepError as exc:
        r.fail("file", str(exc))
    label = label or data.get("name") or Path(scenario_path).stem
    return ScenarioSource(label=str(label), data=data, source=file, base=str(Path(scenario_path).parent),
                          overrides=overrides, origin=str(scenario_path), group=group)


def _read_recorded_entry(table, path: str, base: Path, i: int) -> list:
    from .. import recorded
    r = _table(table, path, f"recorded[{i}]")
    overrides = _overrides_table(_take_table(r, "set"), path, f"recorded[{i}].set")
    group = r.take("group", "str", "recorded")
    params = r.rest()       # passed on to recorded.window_scenarios, which checks them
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
    for key, value in overrides:
        current = get_key(data, parse_key(key))
        if current is None:
            current = _default(key)
        number = isinstance(current, (int, float)) and not isinstance(current, bool)
        flags = [value] if not isinstance(value, list) else value
        if number and any(isinstance(v, bool) for v in flags):
            raise SweepError(f"{where}: {key}: must be a number, got {json.dumps(value)} (a boolean)")
