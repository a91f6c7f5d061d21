"""`safeplan list` and `safeplan check`: the shipped scenarios, and scenario and sweep files validated."""
from __future__ import annotations

import sys
from pathlib import Path

from .errors import SafeplanError


def cmd_list(args) -> int:
    from .scenario import SCENARIO_DIR, list_scenarios, load_scenario
    print(f"shipped scenarios ({SCENARIO_DIR}):")
    for n in list_scenarios():
        try:
            s = load_scenario(n)
            print(f"  {n:<20} {s.description}")
        except SafeplanError as exc:
            print(f"  {n:<20} (invalid: {exc})")
    return 0


def _is_sweep_file(name: str) -> bool:
    """Whether `name` is a sweep file (a path whose TOML has `axes`, `recorded` or a `scenarios` list at the top and
    no `world`), or the name of a shipped sweep that is not a shipped scenario."""
    import tomllib

    from .scenario import list_scenarios
    from .sweep.load import find_sweep
    p = Path(name)
    if not p.is_file():
        if name in list_scenarios() or name.removesuffix(".toml") in list_scenarios():
            return False
        try:
            p = find_sweep(name)
        except SafeplanError:
            return False
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False     # the scenario reader reports what is wrong with it
    return "world" not in raw and ("axes" in raw or "recorded" in raw or isinstance(raw.get("scenarios"), list))


def cmd_check(args) -> int:
    from .scenario import check_scenario
    from .sweep import load_sweep
    bad = 0
    for f in args.files:
        try:
            if _is_sweep_file(f):
                sw = load_sweep(f)  # builds and validates every scenario with every episode's overrides
                print(f"{sw.path}: ok (sweep {sw.name!r}: {len(sw)} episodes, {len(sw.scenarios)} scenarios)")
                continue
            s = check_scenario(f)   # also builds every predictor, planner and person, as `run` would
            print(f"{s.source}: ok ({len(s.humans)} humans, {len(s.world.obstacles)} obstacles, "
                  f"{s.predictor.kind} + {s.planner.kind})")
        except SafeplanError as exc:
            print(f"error: {exc}", file=sys.stderr)
            bad += 1
    return 1 if bad else 0
