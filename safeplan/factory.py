"""Builds a scenario's predictors and planners: `build_predictor`, `build_planner`, and one
`reach.OnlinePredictor` per person for the closed loop (`online_predictors`).

Every predictor carries its `kind` ("bafrs", "bayes", "frs", "cv", ...); nothing is looked up by class name.
A scenario whose `predictor.calibration` names a calibration file (written by `safeplan calibrate` or
`reach.Calibration.save`) predicts every person with that calibration (`reach.Calibration.online`): its fitted
model, predictor, look-ahead step and conformal margins replace the scenario's model and predictor settings.
"""
from __future__ import annotations

from pathlib import Path

import reach

from .errors import SafeplanError, ScenarioError
from .scenario import PLANNER_KINDS, PREDICTOR_KINDS, PredictorConfig, Scenario

#: Default keyword arguments of each predictor when the scenario gives none (see scenarios/*.toml). The BA-FRS's
#: belief allowance is pinned to the worst-model bound, with which the closed-loop results were measured
#: (`reach.BAFRSPredictor`'s own default for two hypotheses is "least").
PREDICTOR_DEFAULTS = {
    "bafrs": dict(delta=0.2, cell=0.2, belief_cells=21, belief_estimate="bound"),
    "bayes": dict(mass=0.95),
    "frs": dict(cell=0.2),
}


def build_predictor(config: PredictorConfig, model, kind: str | None = None, shared: dict | None = None
                    ) -> reach.Predictor:
    """The predictor of `kind` for one person's `reach.HumanModel`, with the scenario's settings.

    reach.BAFRSPredictor(model, gamma, r0, **[predictor.bafrs]), reach.BayesPredictor(model,
    initial_radius = r0, **[predictor.bayes]) or reach.FullFRSPredictor(model speed, r0, **[predictor.frs]),
    with `PREDICTOR_DEFAULTS` for the keys the scenario does not set.

    For a BA-FRS of a model with the symmetry of `reach.is_symmetric` (rational / irrational around a nominal
    heading, as for people whose heading is observed) and `predictor.bafrs.cache = true` (the default), the
    predictor is a view of a `reach.CachedBAFRSPredictor` at the model's heading: the sets are looked up in a
    table of the belief and moved rigidly, and one table serves every person and replan with the same
    parameters.

    Parameters
    ----------
    config : safeplan.scenario.PredictorConfig
        The scenario's `[predictor]` table (gamma, r0 (m), per-kind keyword arguments).
    model : reach.HumanModel
        The person's model.
    kind : str or None, optional
        "bafrs", "bayes" or "frs"; None (default) uses `config.kind`.
    shared : dict or None, optional
        Keeps the BA-FRS symmetry tables between calls; without it each call makes its own.

    Returns
    -------
    reach.Predictor
        The predictor (`predict(position, belief, times) -> reach.Occupancy`).

    Raises
    ------
    ScenarioError
        Naming `predictor.<kind>`, for an unknown kind or keyword arguments the predictor rejects.
    """
    kind = kind or config.kind
    opts = dict(PREDICTOR_DEFAULTS.get(kind, {}))
    opts.update(config.kwargs(kind))
    try:
        if kind == "bafrs":
            use_cache = bool(opts.pop("cache", True))
            if use_cache and reach.is_symmetric(model) and opts.get("grid") is None:
                return _cached_bafrs(model, config, opts, {} if shared is None else shared)
            return reach.BAFRSPredictor(model, gamma=config.gamma, r0=config.r0, **opts)
        if kind == "bayes":
            return reach.BayesPredictor(model, initial_radius=config.r0, **opts)
        if kind == "frs":
            return reach.FullFRSPredictor(model.speed, r0=config.r0, **opts)
    except TypeError as exc:
        raise ScenarioError(f"predictor.{kind}: {exc} (these keys are passed to the {kind} predictor)") from None
    except ValueError as exc:
        raise ScenarioError(f"predictor.{kind}: {exc}") from None
    raise ScenarioError(f"predictor.kind: {kind!r} is not one of {PREDICTOR_KINDS}")


def _cached_bafrs(model, config: PredictorConfig, opts: dict, shared: dict) -> reach.Predictor:
    """A view at the model's heading of the table of these settings (built once, kept in `shared`)."""
    key = (float(model.sigma), float(model.speed), float(config.gamma), float(config.r0),
           tuple(sorted((k, repr(v)) for k, v in opts.items())))
    table = shared.get(key)
    if table is None:
        canonical = reach.RationalIrrationalHuman(sigma=model.sigma, speed=model.speed, nominal_heading=0.0)
        table = reach.CachedBAFRSPredictor(canonical, gamma=config.gamma, r0=config.r0, **opts)
        shared[key] = table
    return table.with_heading(model.nominal_heading)


def build_planner(scenario: Scenario, kind: str | None = None):
    """The planner of `kind` for the scenario's robot, horizon and dt, with the keyword arguments of
    [planner.nlp] / [planner.spline].

    `human_speed` defaults to the fastest speed of the scenario's people and their models (m/s); the spline
    planner's `goal_tolerance` to the robot's (m).

    Parameters
    ----------
    scenario : safeplan.scenario.Scenario
        The scenario.
    kind : str or None, optional
        "nlp" or "spline"; None (default) uses the scenario's `planner.kind`.

    Returns
    -------
    safeplan.NLPPlanner or safeplan.SplinePlanner
        The planner.

    Raises
    ------
    ScenarioError
        Naming `planner.<kind>`, for an unknown kind or keyword arguments the planner rejects (a `PlannerError`
        for values it rejects).
    """
    cfg = scenario.planner
    kind = kind or cfg.kind
    opts = dict(horizon=cfg.horizon, dt=cfg.dt)
    opts.update(cfg.kwargs(kind))          # [planner.<kind>] may set its own horizon or dt
    car = scenario.robot.car()
    human_speed = max([h.speed for h in scenario.humans] + [h.model.speed for h in scenario.humans] + [0.0])
    opts.setdefault("human_speed", human_speed)
    try:
        if kind == "nlp":
            from .planners import NLPPlanner
            return NLPPlanner(car, **opts)
        if kind == "spline":
            from .planners import SplinePlanner
            opts.setdefault("goal_tolerance", scenario.robot.goal_tolerance)   # the episode ends within it
            return SplinePlanner(car, **opts)
    except TypeError as exc:
        raise ScenarioError(f"planner.{kind}: {exc} (these keys are passed to the {kind} planner)") from None
    raise ScenarioError(f"planner.kind: {kind!r} is not one of {PLANNER_KINDS}")


def planner_kind(planner) -> str:
    """The kind of a planner object: its `kind` attribute, else "nlp" / "spline" for the shipped planners, else
    its class name."""
    kind = getattr(planner, "kind", None)
    if isinstance(kind, str):
        return kind
    from . import planners
    for name, k in (("NLPPlanner", "nlp"), ("SplinePlanner", "spline")):
        cls = getattr(planners, name, None)
        if cls is not None and isinstance(planner, cls):
            return k
    return type(planner).__name__


def predictor_kind(predictor) -> str:
    """A predictor's `kind` (its class name if it has none)."""
    kind = getattr(predictor, "kind", None)
    return kind if isinstance(kind, str) else type(predictor).__name__


def calibration_path(scenario: Scenario) -> Path | None:
    """The scenario's `predictor.calibration` file (relative paths from the scenario file's folder), or None."""
    path = getattr(scenario.predictor, "calibration", None)
    if path is None:
        return None
    path = Path(path)
    if not path.is_absolute():
        src = Path(scenario.source)
        if src.suffix == ".toml" and (src.parent / path).exists():
            path = src.parent / path
    return path


def _observes_heading(human) -> bool:
    return human.model.kind == "rational_irrational" and human.model.nominal == "observed"


def online_predictors(scenario: Scenario, predictor=None, models=None) -> tuple:
    """One `reach.OnlinePredictor` per person of the scenario, from the `predictor` argument of `simulate`.

    When the scenario names a calibration file (`predictor.calibration`) and `predictor` is None or a kind, the
    calibration decides the predictor (so that sweeps, which always pass the scenario's kind, use it too); the
    episode's predictor kind is then the calibration's. A predictor of a shipped kind with a model (`.human`) is
    rebuilt for every new observed heading (nominal = "observed").

    Parameters
    ----------
    scenario : safeplan.scenario.Scenario
        The scenario (people, their models and priors, `[predictor]` settings).
    predictor : None or str or object or list or callable, optional
        None or a kind (the scenario's kind by default), a predictor object (for every person), a list with
        one per person, or a factory f(human_config, model) -> predictor.
    models : list of reach.HumanModel or None, optional
        The people's models; None (default) builds them from the scenario.

    Returns
    -------
    kind : str
        The episode's predictor kind.
    onlines : list of reach.OnlinePredictor
        One per person, in the scenario's order.

    Raises
    ------
    ScenarioError
        For an unknown kind, bad predictor settings, or a calibration file that cannot be read (naming the
        scenario file).
    SafeplanError
        For a list of the wrong length or a `predictor` of none of the accepted forms.
    """
    sc, pcfg = scenario, scenario.predictor
    models = [h.model.build() for h in sc.humans] if models is None else list(models)
    n = len(sc.humans)
    cal_path = calibration_path(sc) if predictor is None or isinstance(predictor, str) else None
    if cal_path is not None:
        try:
            cal = reach.Calibration.load(cal_path)
        except reach.ReachError as exc:
            raise ScenarioError(f"{sc.source}: predictor.calibration: {exc}") from None
        return cal.predictor, [cal.online() for _ in range(n)]
    if predictor is None or isinstance(predictor, str):
        kind = predictor or pcfg.kind
        if kind not in PREDICTOR_KINDS:
            raise ScenarioError(f"predictor.kind: {kind!r} is not one of {PREDICTOR_KINDS}")
        shared: dict = {}                                             # one symmetry table per settings
        build_predictor(pcfg, models[0], kind, shared) if n else None  # bad settings fail here, once
        sources = [lambda m, k=kind: build_predictor(pcfg, m, k, shared)] * n
    elif isinstance(predictor, (list, tuple)):
        if len(predictor) != n:
            raise SafeplanError(f"simulate: {len(predictor)} predictors given for {n} humans")
        sources = list(predictor)
    elif hasattr(predictor, "predict"):
        sources = [predictor] * n
    elif callable(predictor):
        sources = [predictor(h, m) for h, m in zip(sc.humans, models)]
    else:
        raise SafeplanError(f"simulate: predictor must be None, a kind {PREDICTOR_KINDS}, a predictor, a list of "
                            f"them or a factory f(human_config, model), got {predictor!r}")
    onlines = []
    for h, m, src in zip(sc.humans, models, sources):
        observed = _observes_heading(h)
        if hasattr(src, "predict") and observed and hasattr(src, "human") and predictor_kind(src) in PREDICTOR_KINDS:
            src = (lambda m_, k=predictor_kind(src), sh={}: build_predictor(pcfg, m_, k, sh))
        onlines.append(reach.OnlinePredictor(m, h.model.prior, src, gamma=pcfg.gamma, horizon=pcfg.horizon,
                                             step=pcfg.step, observed_heading=observed, r0=pcfg.r0,
                                             clip_speed=h.model.speed if pcfg.clip_to_reach else None))
    if predictor is None or isinstance(predictor, str):
        return predictor or pcfg.kind, onlines
    return (predictor_kind(onlines[0].predictor) if onlines else "custom"), onlines
