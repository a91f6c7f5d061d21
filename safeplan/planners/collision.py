"""The collision model both planners optimise against: distance grids at the plan's sample times plus margins.

At sample k (time t0 + k dt) a plan must keep its sample point at least `human_clearance[k]` from the humans'
sets at that time and `obstacle_clearance` from the static obstacles, measured in the grids of `sdf`:

    human_clearance[k] = r + max(v_max dt, (v_max + v_human) dt / 2) + buffer + 0.5 h_k
    obstacle_clearance = r + v_max dt / 2 + buffer + 0.1 h_obstacles

- r is the robot radius;
- v_max dt covers the robot's motion over a whole step: between output times `Occupancy.at` gives the union
  of the two neighbouring sets, so a set applies over the whole interval around a sample (the exact check
  uses the same semantics); (v_max + v_human) dt / 2 covers a set that moves continuously at v_human;
- static obstacles do not move, so half a robot step is enough;
- h_k is the spacing of the humans' grid at sample k: their distances are within half a cell of the truth
  (`sdf`, tests/test_planner_sdf.py); the obstacles' grid is exact at its nodes and only its interpolation
  errs (a tenth of a cell is asked for).
The grids only steer; every returned plan is checked exactly with shapely (`safeplan.plan.check_trajectory`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from reach import Occupancy

from ..plan import Problem
from ..robot import DubinsCar
from .sdf import SDFStack, human_sdf_stack, obstacle_sdf

_TIME_TOL = 1e-9  # s, as `reach.Occupancy.at`


def sets_around(occ: Occupancy, t: float) -> tuple:
    """The sets of `occ` whose union is its set at time t (s) (`safeplan.plan.set_at`): the first set before its
    range, the last after it, set k at output time k (within 1e-9 s), else the two sets around t.

    The grids rasterize each of them as a layer of the same slice (a node is inside the union when it is
    inside one of them), so the union polygon itself is never computed, and each set's edges are extracted
    once however many samples it serves (`sdf.geometry_edges` caches them per geometry object)."""
    times = occ.times
    if t <= times[0]:
        return (occ.sets[0],)
    if t >= times[-1]:
        return (occ.sets[-1],)
    i = int(np.searchsorted(times, t))
    if abs(times[i] - t) <= _TIME_TOL:
        return (occ.sets[i],)
    if abs(times[i - 1] - t) <= _TIME_TOL:
        return (occ.sets[i - 1],)
    return occ.sets[i - 1], occ.sets[i]


@dataclass
class CollisionGrids:
    """Grids and required clearances (m) for the N samples t_1..t_N of one planning call."""

    humans: SDFStack          # K = N slices, one per sample time
    obstacles: SDFStack       # K = 1
    human_clearance: np.ndarray  # (N,) metres
    obstacle_clearance: float    # metres
    build_time: float            # seconds

    def human_distance(self, points) -> np.ndarray:
        """Grid distance (..., N) from sample points (..., N, 2) to the humans' sets at the sample times."""
        return self.humans.lookup(points)

    def obstacle_distance(self, points) -> np.ndarray:
        """Grid distance (...,) from points (..., 2) to the static obstacles."""
        pts = np.asarray(points, dtype=float)
        return self.obstacles.lookup(pts.reshape(-1, 1, 2))[:, 0].reshape(pts.shape[:-1])


class CollisionModel:
    """Builds `CollisionGrids` for a robot, a horizon (s) and a step dt (s).

    grid_size: nodes per side of each humans' grid; obstacle_grid_size: of the obstacles' grid;
    human_speed (m/s) and buffer (m) enter the margins (module docstring).
    """

    def __init__(self, robot: DubinsCar, horizon: float, dt: float, grid_size: int = 41,
                 obstacle_grid_size: int = 81, human_speed: float = 0.6, buffer: float = 0.02):
        self.robot = robot
        self.horizon = horizon
        self.dt = dt
        self.grid_size = grid_size
        self.obstacle_grid_size = obstacle_grid_size
        self.human_speed = human_speed
        self.buffer = buffer
        self.human_margin = max(robot.v_max * dt, (robot.v_max + human_speed) * dt / 2) + buffer
        self.obstacle_margin = robot.v_max * dt / 2 + buffer
        self.pad = robot.radius + self.human_margin + 0.45  # window pad around the sets (m)
        self._obstacle_cache: dict = {}

    def clear(self) -> None:
        """Drop the cached obstacle grids."""
        self._obstacle_cache.clear()

    def _obstacle_grid(self, problem: Problem, half: float) -> SDFStack:
        """The obstacles' grid around the start, reused while the obstacles and the window's 0.25 m cell stay."""
        quantum = 0.25
        cell = tuple(np.round(problem.state[:2] / quantum).astype(int))
        key = (tuple(g.wkb for g in problem.obstacles), cell)
        grid = self._obstacle_cache.get(key)
        if grid is None:
            grid = obstacle_sdf(problem.obstacle_union, np.array(cell) * quantum, half + quantum,
                                self.obstacle_grid_size)
            if len(self._obstacle_cache) > 16:
                self._obstacle_cache.clear()
            self._obstacle_cache[key] = grid
        return grid

    def grids(self, problem: Problem, times) -> CollisionGrids:
        """Grids for the sample times times[1:] (absolute s) of one planning call."""
        started = time.perf_counter()
        times = np.asarray(times, dtype=float)
        offsets = times[1:] - times[0]
        x0 = problem.state[:2]
        n = len(offsets)
        reach = self.robot.v_max * offsets + self.pad
        slice_sets = [[g for occ in problem.humans for g in sets_around(occ, t)] for t in times[1:]]
        humans = human_sdf_stack(slice_sets, np.repeat(x0[None], n, axis=0), reach, self.pad, self.grid_size)
        obstacles = self._obstacle_grid(problem, self.robot.v_max * float(offsets[-1]) + self.pad)
        human_clear = self.robot.radius + self.human_margin + 0.5 * humans.spacing
        obstacle_clear = self.robot.radius + self.obstacle_margin + 0.1 * float(obstacles.spacing[0])
        return CollisionGrids(humans, obstacles, human_clear, obstacle_clear, time.perf_counter() - started)
