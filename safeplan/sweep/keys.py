"""The axis names of a sweep file and the scenario keys they stand for.

A sweep file names scenario settings by dotted paths into the scenario file's tables
('humans[0].model.prior', 'predictor.bafrs.delta'); the dotted keys themselves (`parse_key`, `render_key`,
`get_key`, `set_key`) live in `safeplan.config.keys` and are re-exported here. This module adds what is
particular to sweeps: short aliases for common axes, the value an axis writes, and which keys an episode uses.
"""
from __future__ import annotations

from ..config.keys import get_key, parse_key, render_key, set_key

__all__ = ["ALIASES", "PREDICTOR_KINDS", "PLANNER_KINDS", "get_key", "parse_key", "render_key", "set_key",
           "canonical_key", "axis_value", "relevant", "flatten_table"]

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


def canonical_key(name: str) -> str:
    """The scenario key an axis or [set] name stands for (aliases resolved, 'humans.0.x' -> 'humans[0].x')."""
    return render_key(parse_key(ALIASES.get(name, name)))


def axis_value(key: str, value):
    """The value actually written into the scenario for `key` (a number p for a 2-hypothesis prior -> [p, 1-p])."""
    if key.endswith("model.prior") and isinstance(value, (int, float)) and not isinstance(value, bool):
        return [float(value), 1.0 - float(value)]
    return value


def relevant(key: str, predictor: str, planner: str) -> bool:
    """False for the options of a predictor or planner kind the episode does not use."""
    parts = parse_key(key)
    if len(parts) >= 3 and parts[0] == "predictor" and parts[1] in PREDICTOR_KINDS:
        return parts[1] == predictor
    if len(parts) >= 3 and parts[0] == "planner" and parts[1] in PLANNER_KINDS:
        return parts[1] == planner
    return True


def flatten_table(table: dict, prefix: str = ""):
    """Dotted (key, value) pairs of a `set` or axes table; bare dotted TOML keys (run.duration = 1) nest, so
    undo that."""
    for key, value in table.items():
        name = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            yield from flatten_table(value, name)
        else:
            yield name, value
