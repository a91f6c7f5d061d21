"""reach: Hamilton-Jacobi level sets (Numba) and reachability-based prediction of people.

`reach` never imports `safeplan`; its hand-over to planners is `reach.Occupancy`.
"""
from .errors import GridError, ModelError, OccupancyError, ReachError, SettingsError
from .grid import Grid
from .occupancy import Occupancy, contour_set

__all__ = ["Grid", "Occupancy", "contour_set", "ReachError", "GridError", "SettingsError", "OccupancyError",
           "ModelError"]
from .solver import Settings, Solution, solve, default_margin
from .systems import ConstantSpeedHuman, DubinsCar, System

__all__ += ["Settings", "Solution", "solve", "default_margin", "System", "ConstantSpeedHuman", "DubinsCar"]
