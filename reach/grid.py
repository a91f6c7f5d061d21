"""Uniform N-D grids with optional periodic axes, and signed-distance initial values on them."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .errors import GridError

#: The most memory (bytes) a computation on a grid may ask for: a grid whose single float64 array over all its
#: points would need more, or a prediction whose arrays together would (`check_memory`), is refused with a
#: GridError before anything is allocated. Set `reach.grid.MEMORY_LIMIT_BYTES` to allow more.
MEMORY_LIMIT_BYTES = 2 * 1024 ** 3


def check_memory(n_bytes: float, what: str) -> None:
    """Raise GridError when `n_bytes` (an estimate of what `what` would allocate) exceeds MEMORY_LIMIT_BYTES."""
    if not n_bytes <= MEMORY_LIMIT_BYTES:
        raise GridError(f"{what} would need {n_bytes / 1024 ** 3:.3g} GiB, more than the limit "
                        f"reach.grid.MEMORY_LIMIT_BYTES = {MEMORY_LIMIT_BYTES / 1024 ** 3:.3g} GiB "
                        f"(shorten the horizon, coarsen the grid, or raise the limit)")


def solve_bytes(grid: "Grid", n_times: int) -> float:
    """An estimate (bytes) of what `reach.solve` allocates on `grid` for `n_times` output times: the output
    (n_times arrays) and about 3 ndim + 4 work arrays (padded values, gradients, dissipation), float64."""
    return 8.0 * grid.size * (int(n_times) + 3 * grid.ndim + 4)


@dataclass(frozen=True, eq=False)
class Grid:
    """A uniform grid on the box [lo, hi] with `shape` points per axis.

    Non-periodic axes include both ends (spacing (hi - lo) / (n - 1)); a periodic axis of period
    hi - lo has n points lo + i (hi - lo) / n, so hi itself is the same point as lo.

    Parameters
    ----------
    lo : sequence of float, shape (ndim,)
        Lower corner of the box, in the units of each axis (m for positions, rad for a heading, 1 for a
        belief). A scalar gives a 1-D grid.
    hi : sequence of float, shape (ndim,)
        Upper corner of the box; every ``hi[i] > lo[i]``, both finite.
    shape : sequence of int, shape (ndim,)
        Number of points per axis, at least 5 each (the WENO5 stencil).
    periodic : bool, sequence of bool or sequence of int, optional
        Which axes are periodic (period ``hi - lo``): one bool for all axes, one bool per axis, or the
        indices of the periodic axes. Default: none.

    Raises
    ------
    GridError
        When the lengths differ, an axis has ``lo >= hi``, a non-finite end or fewer than 5 points, a periodic
        axis index is out of range, or one float64 array over the grid would exceed
        ``reach.grid.MEMORY_LIMIT_BYTES``.

    Notes
    -----
    The grid is immutable; ``lo``, ``hi``, ``shape`` and ``periodic`` are stored as tuples (``periodic`` as
    one bool per axis).
    """

    lo: tuple
    hi: tuple
    shape: tuple
    periodic: tuple = field(default=None)

    def __post_init__(self):
        lo = tuple(float(v) for v in np.atleast_1d(np.asarray(self.lo, dtype=float)))
        hi = tuple(float(v) for v in np.atleast_1d(np.asarray(self.hi, dtype=float)))
        shape = tuple(int(v) for v in np.atleast_1d(self.shape))
        ndim = len(shape)
        if not (len(lo) == len(hi) == ndim):
            raise GridError(f"lo {lo}, hi {hi} and shape {shape} must have the same length")
        if ndim < 1:
            raise GridError("a grid needs at least one axis")
        periodic = self.periodic
        if periodic is None:
            periodic = (False,) * ndim
        elif isinstance(periodic, (bool, np.bool_)):
            periodic = (bool(periodic),) * ndim
        elif len(periodic) == ndim and all(isinstance(p, (bool, np.bool_)) for p in periodic):
            periodic = tuple(bool(p) for p in periodic)
        else:  # a sequence of axis indices
            idx = {int(p) for p in periodic}
            if any(i < 0 or i >= ndim for i in idx):
                raise GridError(f"periodic axes {sorted(idx)} out of range for a {ndim}-D grid")
            periodic = tuple(i in idx for i in range(ndim))
        for i in range(ndim):
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])) or hi[i] <= lo[i]:
                raise GridError(f"axis {i}: need finite lo < hi, got lo={lo[i]}, hi={hi[i]}")
            if shape[i] < 5:
                raise GridError(f"axis {i}: need at least 5 points (the WENO5 stencil), got {shape[i]}")
        check_memory(8.0 * math.prod(shape), f"a grid of shape {shape} over lo={lo}, hi={hi} (one float64 array)")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "periodic", periodic)

    @property
    def ndim(self) -> int:
        """Number of axes."""
        return len(self.shape)

    @cached_property
    def spacing(self) -> np.ndarray:
        """Grid spacing per axis, shape (ndim,), in the units of each axis: (hi - lo) / (n - 1), or (hi - lo) / n on a
        periodic axis."""
        return np.array([(h - l) / (n if p else n - 1)
                         for l, h, n, p in zip(self.lo, self.hi, self.shape, self.periodic)])

    @cached_property
    def axes(self) -> tuple:
        """Coordinates along each axis: a tuple of ndim 1-D arrays, axis i of shape (shape[i],)."""
        return tuple(l + d * np.arange(n) for l, d, n in zip(self.lo, self.spacing, self.shape))

    @property
    def size(self) -> int:
        """Number of grid points, prod(shape)."""
        return int(np.prod(self.shape))

    def mesh(self) -> tuple:
        """Coordinates of every grid point.

        Returns
        -------
        tuple of numpy.ndarray
            ndim arrays, each of the grid's shape (indexing 'ij'): element i holds coordinate i of every point.
        """
        return tuple(np.meshgrid(*self.axes, indexing="ij"))

    @cached_property
    def periodic_mask(self) -> np.ndarray:
        """Which axes are periodic, bool array of shape (ndim,)."""
        return np.array(self.periodic, dtype=np.bool_)

    def _diff(self, axis: int, c: float) -> np.ndarray:
        """Coordinate minus c along one axis (wrapped to [-L/2, L/2) on a periodic axis), broadcastable."""
        x = self.axes[axis] - c
        if self.periodic[axis]:
            period = self.hi[axis] - self.lo[axis]
            x = (x + period / 2) % period - period / 2
        shape = [1] * self.ndim
        shape[axis] = self.shape[axis]
        return x.reshape(shape)

    def _dims(self, dims, n):
        dims = tuple(range(n)) if dims is None else tuple(int(d) for d in dims)
        if len(dims) != n:
            raise GridError(f"{n} coordinates given for dims {dims}")
        for d in dims:
            if d < 0 or d >= self.ndim:
                raise GridError(f"dimension {d} out of range for a {self.ndim}-D grid")
        return dims

    def ball(self, center, radius: float, dims=None) -> np.ndarray:
        """Signed distance to the ball |z[dims] - center| <= radius (a cylinder over the other axes).

        Distances along a periodic axis are taken the short way round.

        Parameters
        ----------
        center : array_like, shape (k,)
            Center of the ball over the axes `dims`, in their units (e.g. m).
        radius : float
            Radius, > 0, in the units of the chosen axes.
        dims : sequence of int, optional
            The k axes the ball lives in. Default: the first k axes, k = len(center).

        Returns
        -------
        numpy.ndarray
            Array of the grid's shape: negative inside, zero on the sphere, positive outside, in the units of
            the chosen axes.

        Raises
        ------
        GridError
            When `center` is not finite, `radius` is not positive, or `dims` does not match `center` or the grid.
        """
        center = np.atleast_1d(np.asarray(center, dtype=float))
        if not np.all(np.isfinite(center)):
            raise GridError(f"ball center {center} is not finite")
        if not (np.isfinite(radius) and radius > 0):
            raise GridError(f"ball radius must be positive, got {radius}")
        dims = self._dims(dims, len(center))
        sq = np.zeros((1,) * self.ndim)
        for d, c in zip(dims, center):
            sq = sq + self._diff(d, c) ** 2
        return np.broadcast_to(np.sqrt(sq) - radius, self.shape).copy()

    def box(self, lo, hi, dims=None) -> np.ndarray:
        """Exact signed distance to the box lo <= z[dims] <= hi (extended along the other axes).

        Parameters
        ----------
        lo : array_like, shape (k,)
            Lower corner of the box over the axes `dims`, in their units.
        hi : array_like, shape (k,)
            Upper corner; every ``hi > lo``, all finite.
        dims : sequence of int, optional
            The k axes the box lives in. Default: the first k axes, k = len(lo).

        Returns
        -------
        numpy.ndarray
            Array of the grid's shape: negative inside, positive outside, in the units of the chosen axes.

        Raises
        ------
        GridError
            When `lo` and `hi` differ in length, are not finite or not ordered, or `dims` does not match them.
        """
        lo = np.atleast_1d(np.asarray(lo, dtype=float))
        hi = np.atleast_1d(np.asarray(hi, dtype=float))
        if lo.shape != hi.shape or np.any(hi <= lo) or not np.all(np.isfinite(np.r_[lo, hi])):
            raise GridError(f"box needs finite lo < hi of equal length, got lo={lo}, hi={hi}")
        dims = self._dims(dims, len(lo))
        outside_sq = np.zeros((1,) * self.ndim)
        inside = np.full((1,) * self.ndim, -np.inf)
        for d, a, b in zip(dims, lo, hi):
            c, h = (a + b) / 2, (b - a) / 2
            q = np.abs(self._diff(d, c)) - h
            outside_sq = outside_sq + np.maximum(q, 0.0) ** 2
            inside = np.maximum(inside, q)
        sd = np.sqrt(outside_sq) + np.minimum(inside, 0.0)
        return np.broadcast_to(sd, self.shape).copy()

    def index_of(self, point) -> tuple:
        """Nearest grid index of a point.

        Parameters
        ----------
        point : array_like, shape (ndim,)
            A point in the grid's coordinates; wrapped on periodic axes.

        Returns
        -------
        tuple of int
            The index (one int per axis) of the nearest grid point.

        Raises
        ------
        GridError
            When `point` has the wrong number of coordinates or lies outside a non-periodic axis.
        """
        point = np.atleast_1d(np.asarray(point, dtype=float))
        if point.shape != (self.ndim,):
            raise GridError(f"point {point} has {point.size} coordinates for a {self.ndim}-D grid")
        idx = []
        for i, x in enumerate(point):
            if not self.periodic[i] and not (self.lo[i] - 1e-12 <= x <= self.hi[i] + 1e-12):
                raise GridError(f"coordinate {x} on axis {i} is outside the grid [{self.lo[i]}, {self.hi[i]}]")
            k = int(round((x - self.lo[i]) / self.spacing[i]))
            idx.append(k % self.shape[i] if self.periodic[i] else min(max(k, 0), self.shape[i] - 1))
        return tuple(idx)

    def contains_point(self, point, dims=None) -> bool:
        """Whether a point lies inside the grid's box (periodic axes contain every value).

        Parameters
        ----------
        point : array_like, shape (k,)
            Coordinates over the axes `dims`.
        dims : sequence of int, optional
            The k axes the coordinates refer to. Default: the first k axes.

        Returns
        -------
        bool
            True when lo[d] <= point <= hi[d] on every non-periodic axis d in `dims`.
        """
        point = np.atleast_1d(np.asarray(point, dtype=float))
        dims = self._dims(dims, len(point))
        return all(self.periodic[d] or (self.lo[d] <= x <= self.hi[d]) for d, x in zip(dims, point))

    def sub(self, dims) -> "Grid":
        """The grid restricted to some axes.

        Parameters
        ----------
        dims : sequence of int
            The axes to keep, in the order wanted.

        Returns
        -------
        Grid
            A grid over those axes with their lo, hi, shape and periodicity.
        """
        dims = tuple(dims)
        return Grid(tuple(self.lo[d] for d in dims), tuple(self.hi[d] for d in dims),
                    tuple(self.shape[d] for d in dims), tuple(self.periodic[d] for d in dims))

    def shifted(self, offset) -> "Grid":
        """The same grid translated by `offset`.

        Parameters
        ----------
        offset : array_like, shape (ndim,)
            Translation per axis, in the units of each axis.

        Returns
        -------
        Grid
            A grid with lo + offset, hi + offset and the same shape and periodicity.
        """
        offset = np.asarray(offset, dtype=float)
        return Grid(tuple(np.asarray(self.lo) + offset), tuple(np.asarray(self.hi) + offset), self.shape, self.periodic)

    def __repr__(self):
        return f"Grid(lo={self.lo}, hi={self.hi}, shape={self.shape}, periodic={self.periodic})"
