"""Errors raised by `reach`: every one is a `ValueError` subclass that names the offending value."""


class ReachError(ValueError):
    """Bad input to a `reach` function (a shape, a value or a setting that cannot be used)."""


class GridError(ReachError):
    """A grid definition or a position that does not fit a grid."""


class SettingsError(ReachError):
    """An unknown scheme, integrator, mode or direction, or a CFL number outside (0, 1]."""


class OccupancyError(ReachError):
    """An occupancy queried outside its time range, or built from inconsistent data."""


class ModelError(ReachError):
    """A human model, belief or threshold that cannot be used (negative speed, belief not summing to one, ...)."""


class ReachWarning(UserWarning):
    """A result that is computed but may not be what was meant (for example a set that vanished numerically)."""


class TruncatedPredictionError(GridError):
    """A predicted set reached the edge of the grid it was computed on, so the person may be outside it.

    `time` (s) is the first output time at which the set came within `reach.grid_edges.EDGE_CELLS` cells of the
    boundary of the (x, y) grid; `bounds` = (xmin, ymin, xmax, ymax) of that grid (m).
    """

    def __init__(self, message: str, time: float, bounds: tuple):
        super().__init__(message)
        self.time = float(time)
        self.bounds = tuple(float(b) for b in bounds)
