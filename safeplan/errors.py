"""Errors raised by `safeplan`: `ValueError` subclasses that name the offending value."""


class SafeplanError(ValueError):
    """Bad input to a `safeplan` function."""


class ConfigError(SafeplanError):
    """A configuration file (TOML) that cannot be used; the message names the file, the key and the problem."""


class ScenarioError(ConfigError):
    """A scenario file that cannot be used; the message names the file, the key and the problem."""


class EpisodeError(SafeplanError):
    """An episode log that cannot be read; the message names the file and what is wrong."""


class PlannerError(SafeplanError):
    """Bad input to a planner (NaN state, negative limits, invalid polygons, ...)."""
