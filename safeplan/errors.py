"""Errors raised by `safeplan`: `ValueError` subclasses that name the offending value."""


class SafeplanError(ValueError):
    """Bad input to a `safeplan` function."""


class ScenarioError(SafeplanError):
    """A scenario file that cannot be used; the message names the file, the key and the problem."""


class PlannerError(SafeplanError):
    """Bad input to a planner (NaN state, negative limits, invalid polygons, ...)."""
