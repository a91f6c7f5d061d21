"""Checks of the numbers and addresses a sweep (or the command line) is given, before anything runs: a clear
`SweepError` (or an argparse error) naming the option and the value, never a failure inside a worker."""
from __future__ import annotations

import argparse
import math
import re

from .spec import SweepError

_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_HOST = r"(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?)"
_WITH_SCHEME = re.compile(rf"^(?:{'|'.join(_SCHEMES)})://{_HOST}(?::(\d+))?/?$")
_BARE = re.compile(rf"^{_HOST}:(\d+)$")


def check_count(option: str, value, minimum: int = 1):
    """`value` as an int >= minimum (None passes through); SweepError naming `option` otherwise."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int):
        try:
            as_int = int(value)
        except (TypeError, ValueError):
            as_int = None
        if as_int is None or as_int != value:
            raise SweepError(f"{option}: must be a whole number, got {value!r}")
        value = as_int
    if value < minimum:
        raise SweepError(f"{option}: must be at least {minimum}, got {value}")
    return value


def check_scheduler(address) -> str:
    """A Dask scheduler address as given ('tcp://host:8786', 'host:8786', 'tls://...', 'inproc://...');
    SweepError naming the value when it is not one. A `distributed.Client` object passes unchanged."""
    if hasattr(address, "get_executor"):
        return address
    if not isinstance(address, str) or not address.strip():
        raise SweepError(f"--scheduler: must be a Dask scheduler address such as tcp://HOST:8786, got {address!r}")
    text = address.strip()
    if text.startswith("inproc://") and len(text) > len("inproc://"):
        return text
    m = _WITH_SCHEME.match(text) or _BARE.match(text)
    port = m.group(1) if m else None
    if m is None or (port is not None and not 1 <= int(port) <= 65535):
        raise SweepError(f"--scheduler: {address!r} is not a Dask scheduler address; expected tcp://HOST:PORT "
                         f"(or HOST:PORT, {', '.join(s + '://' for s in _SCHEMES)}..., as printed by "
                         f"`dask scheduler`)")
    return text


# -- argparse types: the same checks, reported by argparse (usage line, exit status 2) ------------------------

def _argtype(check):
    def parse(text: str):
        try:
            return check(text)
        except SweepError as exc:
            raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[-1]) from None
    parse.__name__ = check.__name__
    return parse


def _int(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise SweepError(f"x: must be a whole number, got {text!r}") from None
    if value < minimum:
        raise SweepError(f"x: must be at least {minimum}, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SweepError(f"x: must be a number, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise SweepError(f"x: must be a positive number of seconds, got {text}")
    return value


positive_int = _argtype(lambda text: _int(text, 1))
positive_int.__name__ = "positive integer"
nonnegative_int = _argtype(lambda text: _int(text, 0))
nonnegative_int.__name__ = "non-negative integer"
positive_float = _argtype(_positive_float)
positive_float.__name__ = "positive number"
scheduler_address = _argtype(check_scheduler)
scheduler_address.__name__ = "scheduler address"
