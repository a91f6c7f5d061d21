"""Distance to the goal around the static obstacles, on a grid (a cost-to-go for sampling planners).

Euclidean distance to the goal leads a local planner into dead ends behind walls; Bansal et al. use the
fast-marching distance on the map instead. Here: Dijkstra on an 8-connected grid (scipy.sparse.csgraph)
over a box around the robot and the goal, with the obstacles grown by the robot radius blocked. Values
are metres along free space; blocked or unreachable nodes get the Euclidean distance plus `BLOCKED`.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from shapely.geometry.base import BaseGeometry

BLOCKED = 100.0  # metres added where the goal cannot be reached through free space


class GoalDistance:
    """Cost-to-go (m) to `goal` on a grid of `spacing` m covering the box `lo`..`hi` (2,), obstacles grown."""

    def __init__(self, goal, obstacles: BaseGeometry, radius: float, lo, hi, spacing: float = 0.1):
        self.goal = np.asarray(goal, dtype=float)
        self.lo = np.asarray(lo, dtype=float)
        self.spacing = float(spacing)
        n = np.maximum(np.ceil((np.asarray(hi, dtype=float) - self.lo) / spacing).astype(int) + 1, 2)
        self.shape = (int(n[0]), int(n[1]))
        ax = self.lo[0] + spacing * np.arange(n[0])
        ay = self.lo[1] + spacing * np.arange(n[1])
        self.hi = np.array([ax[-1], ay[-1]])
        gx, gy = np.meshgrid(ax, ay, indexing="ij")
        euclid = np.hypot(gx - self.goal[0], gy - self.goal[1])
        if obstacles is None or obstacles.is_empty:
            self.values = euclid
            return
        grown = obstacles.buffer(radius, quad_segs=4)
        shapely.prepare(grown)
        blocked = shapely.intersects_xy(grown, gx, gy)
        free = ~blocked
        idx = -np.ones(self.shape, dtype=int)
        idx[free] = np.arange(int(free.sum()))
        rows, cols, weights = [], [], []
        n0, n1 = self.shape
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):  # each undirected neighbour pair once
            ja, jb = (slice(0, n1 - dj), slice(dj, n1)) if dj >= 0 else (slice(-dj, n1), slice(0, n1 + dj))
            a = idx[0:n0 - di, ja]
            b = idx[di:n0, jb]
            ok = (a >= 0) & (b >= 0)
            rows.append(a[ok])
            cols.append(b[ok])
            weights.append(np.full(int(ok.sum()), spacing * math.hypot(di, dj)))
        m = int(free.sum())
        graph = coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m))
        gi = np.clip(np.rint((self.goal - self.lo) / spacing).astype(int), 0, np.array(self.shape) - 1)
        if blocked[gi[0], gi[1]]:  # the goal itself is in a grown obstacle: start from the nearest free node
            d = np.where(free, euclid, np.inf)
            gi = np.array(np.unravel_index(int(np.argmin(d)), self.shape))
        dist = dijkstra(graph.tocsr(), directed=False, indices=int(idx[gi[0], gi[1]]))
        values = np.full(self.shape, np.inf)
        values[free] = dist + euclid[gi[0], gi[1]]
        self.values = np.where(np.isfinite(values), values, euclid + BLOCKED)

    def covers(self, points) -> bool:
        """Whether every point (..., 2) lies inside the grid's box."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return bool(np.all(p >= self.lo) and np.all(p <= self.hi))

    def __call__(self, points) -> np.ndarray:
        """Bilinear cost-to-go (m) at points (..., 2); outside the box, the border value plus the distance to it."""
        p = np.asarray(points, dtype=float)
        clamped = np.clip(p, self.lo, self.hi)
        u = (clamped - self.lo) / self.spacing
        u = np.minimum(u, np.array(self.shape) - 1 - 1e-9)
        i = u.astype(int)
        f = u - i
        v = self.values
        i0, j0 = i[..., 0], i[..., 1]
        fx, fy = f[..., 0], f[..., 1]
        val = ((1 - fx) * (1 - fy) * v[i0, j0] + fx * (1 - fy) * v[i0 + 1, j0]
               + (1 - fx) * fy * v[i0, j0 + 1] + fx * fy * v[i0 + 1, j0 + 1])
        return val + np.hypot(*(p - clamped).reshape(-1, 2).T).reshape(p.shape[:-1])

    def descent_path(self, start, max_length: float) -> np.ndarray:
        """Points (P, 2) from `start` down the cost-to-go (steepest 8-neighbour descent on the grid) toward the
        goal, until the goal or `max_length` metres of path; the goal itself ends the path when reached."""
        start = np.asarray(start, dtype=float)
        ij = np.clip(np.rint((start - self.lo) / self.spacing).astype(int), 0, np.array(self.shape) - 1)
        pts, length = [start], 0.0
        steps = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
        for _ in range(int(max_length / self.spacing) * 2 + 2):
            best, best_val = None, self.values[ij[0], ij[1]]
            for di, dj in steps:
                i, j = ij[0] + di, ij[1] + dj
                if 0 <= i < self.shape[0] and 0 <= j < self.shape[1] and self.values[i, j] < best_val - 1e-12:
                    best, best_val = (i, j), self.values[i, j]
            if best is None:
                break
            ij = np.array(best)
            p = self.lo + self.spacing * ij
            length += float(np.hypot(*(p - pts[-1])))
            pts.append(p)
            if length >= max_length:
                break
        if np.hypot(*(pts[-1] - self.goal)) <= 1.5 * self.spacing:
            pts.append(self.goal.copy())
        return np.array(pts)


class GoalGuide:
    """Per-planner cache of the cost-to-go grid and the intermediate goal ("carrot") it gives.

    The grid is rebuilt when the goal, the obstacles or the (snapped) box around the robot's reach change.
    """

    def __init__(self, radius: float, clearance: float = 0.05):
        self.radius = radius
        self.clearance = clearance
        self._cache = None

    def clear(self) -> None:
        """Drop the cached grid."""
        self._cache = None

    def field(self, goal, obstacles: tuple, union: BaseGeometry, x0, reach: float) -> GoalDistance:
        """The cost-to-go grid for `goal` around the obstacles, covering x0 +- reach (cached).

        The box is snapped to a 2 m lattice, so the grid depends only on the query, never on which queries
        came before (a cached and a fresh planner plan identically)."""
        lo = np.floor((np.minimum(x0, goal) - reach - 2.0) / 2.0) * 2.0
        hi = np.ceil((np.maximum(x0, goal) + reach + 2.0) / 2.0) * 2.0
        key = (tuple(g.wkb for g in obstacles), tuple(np.round(goal, 6)), tuple(lo), tuple(hi))
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        spacing = max(0.1, float(np.max(hi - lo)) / 300)
        field = GoalDistance(goal, union, self.radius + self.clearance, lo, hi, spacing)
        grown = union.buffer(self.radius, quad_segs=4) if not union.is_empty else union
        self._cache = (key, field, grown)
        return field

    def carrot(self, goal, obstacles: tuple, union: BaseGeometry, x0, reach: float) -> np.ndarray:
        """The farthest point within `reach` metres of path along the cost-to-go descent from x0 that the robot
        sees in a straight line past the grown obstacles; the goal itself when it is that point."""
        goal = np.asarray(goal, dtype=float)
        if union.is_empty:
            return goal
        field = self.field(goal, obstacles, union, x0, reach)
        grown = self._cache[2]
        path = field.descent_path(x0, reach)
        from shapely.geometry import LineString
        for p in path[::-1]:
            if np.allclose(p, x0) or not grown.intersects(LineString([x0, p])):
                return p
        return path[min(1, len(path) - 1)]
