"""The full check of a scenario (`safeplan check`): everything `run` builds before its first step is built here.

`load_scenario` checks the file's own keys; the keyword arguments of `[predictor.<kind>]` and
`[planner.<kind>]` are passed on to the predictor and planner classes, which check them when they are built.
`check_scenario` therefore builds, with the same functions `simulate` uses (`safeplan.simulate.build_predictor`,
`build_planner`, `safeplan.agents.make_agents`), every person's model, belief tracker and predictor of every
kind, the planner of every kind and the simulated people, so that a scenario it accepts is one `run` starts
with any `--predictor` / `--planner`. A failure raises `ScenarioError` naming the file and the key: an option
name the class does not take (with the closest one it does), or the option whose value the class refuses
(found by building with that option alone).
"""
from __future__ import annotations

import inspect
from dataclasses import replace

from ..config import describe, did_you_mean, is_number
from ..errors import SafeplanError, ScenarioError
from .spec import PLANNER_KINDS, PREDICTOR_KINDS, Scenario

#: Constructor arguments the scenario sets itself (not options of [predictor.<kind>] / [planner.<kind>]).
_SET_BY_SCENARIO = {"self", "human", "model", "speed", "gamma", "r0", "initial_radius", "robot"}


def predictor_class(kind: str):
    """The predictor class of a [predictor.<kind>] table."""
    import reach
    return {"bafrs": reach.BAFRSPredictor, "bayes": reach.BayesPredictor, "frs": reach.FullFRSPredictor}[kind]


def planner_class(kind: str):
    """The planner class of a [planner.<kind>] table."""
    from .. import planners
    return {"nlp": planners.NLPPlanner, "spline": planners.SplinePlanner}[kind]


#: Options of [predictor.bafrs] that select or tune the symmetry cache (`reach.CachedBAFRSPredictor`), which
#: `safeplan.factory.build_predictor` uses for observed-heading models.
_CACHE_OPTIONS = {"bafrs": ("cache", "belief_intervals", "containment_margin")}


def _check_option_names(source: str, table: str, cls, opts: dict):
    """Raise for an option that is not a keyword argument of cls (unless cls takes **kwargs), or that is not a
    number where the argument's default is one."""
    import reach
    if cls is reach.BAFRSPredictor:
        extra = _CACHE_OPTIONS["bafrs"]
        cache_params = inspect.signature(reach.CachedBAFRSPredictor).parameters
        for key in extra:
            if key in opts:
                value = opts[key]
                if key == "cache" and not isinstance(value, bool):
                    raise ScenarioError(f"{source}: {table}.cache: must be true or false, got {describe(value)}")
                if key != "cache" and (isinstance(value, bool) or not is_number(value)):
                    raise ScenarioError(f"{source}: {table}.{key}: must be a number (default "
                                        f"{cache_params[key].default!r}), got {describe(value)}")
        opts = {k: v for k, v in opts.items() if k not in extra}
    params = inspect.signature(cls).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    names = [n for n in params if n not in _SET_BY_SCENARIO]
    for key, value in opts.items():
        if key not in params or key in _SET_BY_SCENARIO:
            raise ScenarioError(f"{source}: {table}.{key}: unknown option of {cls.__module__.split('.')[0]}."
                                f"{cls.__name__}{did_you_mean(key, names)}")
        default = params[key].default
        if is_number(default) and not is_number(value):
            raise ScenarioError(f"{source}: {table}.{key}: must be a number (default {default!r}), "
                                f"got {describe(value)}")


def _takes_booleans(param: inspect.Parameter) -> bool:
    """Whether a keyword argument may be a bool: its default is one, or (default None) its annotation names bool
    or no number type."""
    if isinstance(param.default, bool):
        return True
    if is_number(param.default):
        return False
    note = param.annotation if isinstance(param.annotation, str) else getattr(param.annotation, "__name__", "")
    return "bool" in note or not ("float" in note or "int" in note)


def refuse_booleans(source: str, table: str, cls, opts: dict) -> None:
    """Raise `ScenarioError` for an option of [table] given as true / false where `cls` takes a number.

    TOML booleans are not numbers, though Python would take them as 1 and 0; this runs when the file is read,
    so `safeplan run` refuses what `safeplan check` does. Names the source, the key and the value."""
    import reach
    params = dict(inspect.signature(cls).parameters)
    if cls is reach.BAFRSPredictor:
        params.update({k: v for k, v in inspect.signature(reach.CachedBAFRSPredictor).parameters.items()
                       if k in _CACHE_OPTIONS["bafrs"]})
    for key, value in opts.items():
        if isinstance(value, bool) and key in params and not _takes_booleans(params[key]):
            default = params[key].default
            shown = "" if default is inspect.Parameter.empty else f" (default {default!r})"
            raise ScenarioError(f"{source}: {table}.{key}: must be a number{shown}, got {describe(value)}; "
                                f"true and false are not numbers")


def _message(exc: Exception, table: str) -> str:
    msg = str(exc)
    return msg[len(table) + 2:] if msg.startswith(table + ": ") else msg


def _build_or_explain(source: str, table: str, build, opts: dict, scene_key: str, what: str):
    """build(opts); on failure, the option that fails alone names the key (else `scene_key`).

    When the build fails without any option too, the scenario itself (`scene_key`) is at fault, not an option.
    """
    try:
        return build(opts)
    except (ValueError, TypeError) as exc:
        first = exc
    try:
        build({})
    except (ValueError, TypeError) as exc:
        msg = _message(exc, table)
        key = scene_key(msg) if callable(scene_key) else scene_key
        raise ScenarioError(f"{source}: {key}: {msg} ({what})") from None
    for key, value in opts.items():
        try:
            build({key: value})
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"{source}: {table}.{key}: {_message(exc, table)} ({what})") from None
    msg = _message(first, table)
    key = scene_key(msg) if callable(scene_key) else scene_key
    raise ScenarioError(f"{source}: {key}: {msg} ({what})") from None


def _scenario_key(msg: str) -> str:
    """The scenario-level key a predictor's complaint is about when no option alone causes it."""
    for word, key in (("r0", "predictor.r0"), ("initial_radius", "predictor.r0"), ("gamma", "predictor.gamma")):
        if word in msg:
            return key
    return "predictor"


def _check_predictors(sc: Scenario, models):
    cfg = sc.predictor
    from ..simulate import build_predictor
    for kind in PREDICTOR_KINDS:
        table = f"predictor.{kind}"
        opts = cfg.kwargs(kind)
        _check_option_names(sc.source, table, predictor_class(kind), opts)
        used = "the scenario's predictor" if kind == cfg.kind else f"used with --predictor {kind}"
        for i, (h, model) in enumerate(zip(sc.humans, models)):
            def build(o, model=model, kind=kind):
                return build_predictor(replace(cfg, options={**cfg.options, kind: o}), model, kind)
            _build_or_explain(sc.source, table, build, opts, _scenario_key,
                              f"{used}, for humans[{i}] {h.name!r}")


def _planner_key(msg: str) -> str:
    """The scenario-level key a planner's complaint is about when no option alone causes it (its number of
    control points follows from the horizon)."""
    if "horizon" in msg or "n_control_points" in msg:
        return "planner.horizon"
    return "planner.dt" if "dt" in msg else "planner"


def _check_planners(sc: Scenario):
    from ..simulate import build_planner
    for kind in PLANNER_KINDS:
        table = f"planner.{kind}"
        opts = sc.planner.kwargs(kind)
        _check_option_names(sc.source, table, planner_class(kind), opts)
        used = "the scenario's planner" if kind == sc.planner.kind else f"used with --planner {kind}"

        def build(o, kind=kind):
            return build_planner(replace(sc, planner=replace(sc.planner, options={**sc.planner.options,
                                                                                  kind: o})), kind)
        _build_or_explain(sc.source, table, build, opts, _planner_key,
                          f"{used}, with planner.horizon = {sc.planner.horizon:g} s, dt = {sc.planner.dt:g} s")


def check_scenario(scenario) -> Scenario:
    """Load (if given a path, shipped name or dict) and fully check a scenario; see the module docstring.

    Parameters
    ----------
    scenario : Scenario, str, Path or dict
        The scenario, a scenario file or shipped name, or a dict in the file layout.

    Returns the `Scenario`; raises `ScenarioError` naming the file and the key of the first problem.
    """
    import reach

    from ..agents import make_agents
    from .files import load_scenario
    from .read import scenario_from_dict

    if isinstance(scenario, dict):
        sc = scenario_from_dict(scenario)
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = load_scenario(scenario)
    models = []
    for i, h in enumerate(sc.humans):
        try:
            m = h.model.build()
            reach.BeliefTracker(m, h.model.prior, gamma=sc.predictor.gamma)
        except (ValueError, TypeError) as exc:
            raise ScenarioError(f"{sc.source}: humans[{i}].model: {exc}") from None
        models.append(m)
    _check_predictors(sc, models)
    _check_planners(sc)
    t_end = sc.run.duration + max(sc.predictor.horizon, sc.planner.horizon) + 1.0
    try:
        make_agents(sc.humans, sc.world, t_end, sc.run.seed)
    except SafeplanError as exc:
        raise ScenarioError(f"{sc.source}: humans: {exc}") from None
    return sc
