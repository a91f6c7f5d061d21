"""Reading TOML configuration files: one reader of tables with typed keys, ranges and did-you-mean errors.

`read_toml(path)` reads a file into a dict (a directory, a missing file, invalid UTF-8 and TOML syntax errors
raise the error class given, naming the file and, where known, the line). `Table(data, source, path)` wraps
one table of it: `take` pops a key, converts it to a kind and checks it; `table` / `tables` descend into
sub-tables and arrays of tables; `done` rejects every key left over as unknown, suggesting the closest known
one. Every message reads `<source>: <dotted key>: <problem>`.

Kinds of `take`:
    "float"          a finite number (an integer is accepted and converted)
    "float_or_inf"   a number, +-inf allowed, NaN not
    "int"            an integer (not a bool, not a float)
    "bool"           true or false
    "str"            a string
    "any"            anything (the caller checks it)
    "vecN"           a list of N finite numbers, as a tuple of floats
    "floats"         a non-empty list of finite numbers, as a tuple of floats
    "points"         a non-empty list of [x, y] pairs of finite numbers, as a tuple of (x, y) tuples
"""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path

from ..errors import ConfigError

#: Marks a key without a default: missing it is an error.
REQUIRED = object()


def describe(value) -> str:
    """A short 'type value' description of a value, for error messages (at most 80 characters)."""
    return f"{type(value).__name__} {value!r}"[:80]


def is_number(value) -> bool:
    """True for an int or float that is not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def positive(v) -> bool:
    return v > 0


def nonneg(v) -> bool:
    return v >= 0


def read_text(path, error=ConfigError, what: str = "configuration") -> str:
    """The contents of the UTF-8 text file at `path`.

    Parameters
    ----------
    path : str or Path
        The file.
    error : type
        The `SafeplanError` subclass to raise (e.g. `ScenarioError`, `RecordingError`).
    what : str
        What the file is, for messages ("scenario", "sweep", "recording", ...).

    Returns
    -------
    str
        The text.

    Raises
    ------
    error
        Naming the file, when it is a directory, cannot be read or is not UTF-8 (with the line of the first bad
        byte).
    """
    p = Path(path)
    if p.is_dir():
        raise error(f"{p}: is a directory, not a {what} file (give the path of a file)")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise error(f"{p}: cannot be read: {exc.strerror or exc}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise error(f"{p}: line {line}: not valid UTF-8 (byte {raw[exc.start]:#04x} at offset {exc.start}); "
                    f"save the file as UTF-8") from None


def read_toml(path, error=ConfigError, what: str = "configuration") -> dict:
    """The contents of the TOML file at `path` as a dict.

    Parameters
    ----------
    path : str or Path
        The file.
    error : type
        The `ConfigError` subclass to raise (e.g. `ScenarioError`).
    what : str
        What the file is, for messages ("scenario", "sweep", ...).

    Returns
    -------
    dict
        The TOML document, as `tomllib` reads it.

    Raises
    ------
    error
        Naming the file, when it is a directory, cannot be read, is not UTF-8 (with the line of the first bad
        byte) or is not valid TOML (with tomllib's line and column).
    """
    p = Path(path)
    if p.is_dir():
        raise error(f"{p}: is a directory, not a {what} file (give the path of a .toml file)")
    text = read_text(p, error, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML: {exc}") from None


def convert(raw, kind: str, fail):
    """`raw` converted to `kind` (see the module docstring); calls fail(problem) (which must raise) if it is not."""
    if kind == "float":
        if not is_number(raw) or not math.isfinite(float(raw)):
            fail(f"must be a finite number, got {describe(raw)}")
        return float(raw)
    if kind == "float_or_inf":
        if not is_number(raw) or math.isnan(float(raw)):
            fail(f"must be a number, got {describe(raw)}")
        return float(raw)
    if kind == "int":
        if isinstance(raw, bool) or not isinstance(raw, int):
            fail(f"must be an integer, got {describe(raw)}")
        return int(raw)
    if kind == "bool":
        if not isinstance(raw, bool):
            fail(f"must be true or false, got {describe(raw)}")
        return raw
    if kind == "str":
        if not isinstance(raw, str):
            fail(f"must be a string, got {describe(raw)}")
        return raw
    if kind == "any":
        return raw
    if kind.startswith("vec"):
        n = int(kind[3:])
        if not isinstance(raw, list) or len(raw) != n or not all(is_number(v) and math.isfinite(v) for v in raw):
            fail(f"must be a list of {n} finite numbers, got {describe(raw)}")
        return tuple(float(v) for v in raw)
    if kind == "floats":
        if not isinstance(raw, list) or not raw or not all(is_number(v) and math.isfinite(v) for v in raw):
            fail(f"must be a non-empty list of finite numbers, got {describe(raw)}")
        return tuple(float(v) for v in raw)
    if kind == "points":
        if (not isinstance(raw, list) or not raw or not all(
                isinstance(p, list) and len(p) == 2 and all(is_number(v) and math.isfinite(v) for v in p)
                for p in raw)):
            fail(f"must be a non-empty list of [x, y] pairs of finite numbers, got {describe(raw)}")
        return tuple((float(p[0]), float(p[1])) for p in raw)
    raise ValueError(f"unknown kind {kind!r}")


def did_you_mean(name: str, known) -> str:
    """'; did you mean 'x'?' for the closest of `known` to `name`, or ' (known: a, b, ...)' if none is close."""
    hint = difflib.get_close_matches(str(name), [str(k) for k in known], n=1)
    if hint:
        return f"; did you mean {hint[0]!r}?"
    return f" (known keys: {', '.join(sorted(map(str, known)))})" if known else ""


class Table:
    """One TOML table being read. `take` pops known keys with checks; `done` rejects whatever is left.

    Parameters
    ----------
    data : dict
        The table (copied; the caller's dict is not changed).
    source : str
        The file (or other origin) named first in every message.
    path : str
        The table's dotted key ('' for the top level), e.g. 'humans[0].model'.
    error : type
        The `ConfigError` subclass raised.
    """

    def __init__(self, data, source: str, path: str = "", error=ConfigError):
        self.source, self.path, self.error = source, path, error
        if not isinstance(data, dict):
            raise error(f"{source}: {path or 'top level'}: must be a table, got {describe(data)}")
        self.data = dict(data)
        self.known: list[str] = []

    def key(self, name: str) -> str:
        """The dotted key of `name` in this table."""
        return f"{self.path}.{name}" if self.path else name

    def fail(self, name: str, problem: str):
        """Raise the error for key `name` of this table."""
        raise self.error(f"{self.source}: {self.key(name)}: {problem}")

    def has(self, name: str) -> bool:
        return name in self.data

    def take(self, name: str, kind: str, default=REQUIRED, check=None, problem: str = "", choices=None):
        """Pop key `name`, converted to `kind`; `default` if absent (an error if REQUIRED).

        check(value) -> bool and `problem` (e.g. "must be positive (m)") add a range check; `choices` (a
        sequence of allowed values) adds a membership check whose message suggests the closest choice.
        """
        self.known.append(name)
        if name not in self.data:
            if default is REQUIRED:
                self.fail(name, "missing (required)")
            return default
        raw = self.data.pop(name)
        value = convert(raw, kind, lambda p: self.fail(name, p))
        if choices is not None and value not in choices:
            self.fail(name, f"{value!r} is not one of {', '.join(map(repr, choices))}"
                            f"{did_you_mean(value, choices) if isinstance(value, str) else ''}")
        if check is not None and not check(value):
            self.fail(name, f"{problem}, got {raw!r}")
        return value

    def table(self, name: str, required: bool = False) -> "Table":
        """Pop sub-table `name` as a Table (an empty one if absent and not required)."""
        self.known.append(name)
        if name not in self.data:
            if required:
                self.fail(name, "missing (required table)")
            return Table({}, self.source, self.key(name), self.error)
        return Table(self.data.pop(name), self.source, self.key(name), self.error)

    def tables(self, name: str) -> list:
        """Pop array of tables `name` ([[name]]) as a list of Tables (empty if absent)."""
        self.known.append(name)
        raw = self.data.pop(name, [])
        if not isinstance(raw, list):
            self.fail(name, f"must be an array of tables ([[{self.key(name)}]]), got {describe(raw)}")
        return [Table(item, self.source, f"{self.key(name)}[{i}]", self.error) for i, item in enumerate(raw)]

    def rest(self) -> dict:
        """Pop and return every key left (for tables passed on as keyword arguments)."""
        out, self.data = self.data, {}
        return out

    def done(self):
        """Raise for the first key not taken: 'unknown key; did you mean ...?'."""
        for name in self.data:
            self.fail(name, "unknown key" + did_you_mean(name, self.known))
