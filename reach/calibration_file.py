"""The TOML file of a calibration (`reach.Calibration.save` / `load`): values written as TOML, and the checked keys
of an every_group calibration (coverage, groups, group_samples, group_margins).
"""
from __future__ import annotations

import math

from .conformal import CalibrationError
from .group_conformal import COVERAGES


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _group_keys(raw: dict, source: str, n_margins: int) -> dict:
    """The keys coverage, groups, group_samples and group_margins of a calibration file, checked (absent in
    files of pooled calibrations and in files written before they existed: "pooled", no groups)."""
    coverage = raw.get("coverage", "pooled")
    if coverage not in COVERAGES:
        raise CalibrationError(f"{source}: coverage = {coverage!r} is not one of {list(COVERAGES)}")
    groups = raw.get("groups", [])
    if not isinstance(groups, list) or not all(isinstance(g, str) and g for g in groups):
        raise CalibrationError(f"{source}: groups must be a list of non-empty strings, got {groups!r}")
    counts = raw.get("group_samples", [])
    if not isinstance(counts, list) or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0
                                               for n in counts):
        raise CalibrationError(f"{source}: group_samples must be a list of sample counts, got {counts!r}")
    rows = raw.get("group_margins", [])
    if not isinstance(rows, list) or not all(isinstance(r, list) and all(_is_number(x) for x in r) for r in rows):
        raise CalibrationError(f"{source}: group_margins must be a list of lists of numbers, got {rows!r}")
    if not len(groups) == len(counts) == len(rows):
        raise CalibrationError(f"{source}: groups ({len(groups)}), group_samples ({len(counts)}) and "
                               f"group_margins ({len(rows)}) must have one entry per group")
    for g, r in zip(groups, rows):
        if len(r) != n_margins:
            raise CalibrationError(f"{source}: group_margins of group {g!r} has {len(r)} entries, margins "
                                   f"{n_margins}")
    if coverage == "every_group" and not groups:
        raise CalibrationError(f"{source}: coverage = 'every_group' needs groups, group_samples and group_margins")
    return {"coverage": coverage, "groups": tuple(groups), "group_samples": tuple(counts),
                "group_margins": tuple(tuple(float(x) for x in r) for r in rows)}


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else ("nan" if math.isnan(v) else repr(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise CalibrationError(f"cannot write {v!r} to a calibration file")


def _to_toml(d: dict) -> str:
    lines = ["# safeplan / reach calibration (reach.Calibration.load reads it)"]
    tables = {k: v for k, v in d.items() if isinstance(v, dict)}
    lines += [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for name, t in tables.items():
        lines += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in t.items()]
    return "\n".join(lines) + "\n"
