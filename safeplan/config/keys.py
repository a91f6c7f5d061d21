"""Dotted keys into nested TOML tables: 'humans[0].model.prior' (or 'humans.0.model.prior') <-> a path.

`parse_key` turns a dotted key into a path (a list of table keys and list indices, '*' for every element),
`render_key` turns a path back into the canonical dotted key, `get_key` / `set_key` read and write a nested dict
(as `tomllib` gives it) at a path. Malformed keys and paths that do not fit the data raise ValueError naming the
problem; callers wrap it in their own `ConfigError` with the file name.
"""
from __future__ import annotations

import copy
import re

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
                raise ValueError(f"{render_key(path[:depth])} is not a list (it is {type(node).__name__})")
            items = node if step == "*" else _index(node, step, path[:depth])
            if step == "*":
                if not node:
                    raise ValueError(f"{render_key(path[:depth])} is empty")
                for item in items:
                    set_key(item, path[depth + 1:], copy.deepcopy(value))
                return
            node = items
            continue
        if not isinstance(node, dict):
            raise ValueError(f"{render_key(path[:depth])} is not a table")
        if step not in node:
            if isinstance(nxt, int) or nxt == "*":
                raise ValueError(f"{render_key(path[:depth + 1])} is not in the scenario")
            node[step] = {}
        node = node[step]
    last = path[-1]
    if last == "*":
        if not isinstance(node, list) or not node:
            raise ValueError(f"{render_key(path[:-1])} is not a non-empty list")
        for i in range(len(node)):
            node[i] = copy.deepcopy(value)
    elif isinstance(last, int):
        if not isinstance(node, list):
            raise ValueError(f"{render_key(path[:-1])} is not a list")
        _index(node, last, path[:-1])
        node[last] = copy.deepcopy(value)
    else:
        if not isinstance(node, dict):
            raise ValueError(f"{render_key(path[:-1])} is not a table")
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
        raise ValueError(f"{render_key(where)}[{i}]: out of range, the scenario has {len(node)} of them "
                         f"(indices 0 to {len(node) - 1})")
    return node[i]


def render_key(path: list) -> str:
    """A path as its canonical dotted key: ['humans', 0, 'speed'] -> 'humans[0].speed'."""
    out = ""
    for step in path:
        out += f"[{step}]" if (isinstance(step, int) or step == "*") else (("." if out else "") + step)
    return out or "top level"
