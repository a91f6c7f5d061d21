"""What a solve keeps of each output time (`OutputKeeper`): the values on the whole grid, or only their projection
onto two axes (the minimum over the others), which is all an occupancy on those axes reads.

Keeping only the projection of a BA-FRS solve on the paper's grid (81 x 81 x 41, 16 output times) stores 16
arrays of 81 x 81 instead of 16 grid-sized ones (34 MB), and reads each output once instead of copying it and
reading the copy again.
"""
from __future__ import annotations

import numpy as np

from .errors import SettingsError
from .schemes import box_copy_finite, box_min_finite

__all__ = ["OUTPUTS", "OutputKeeper", "SolveAgain", "check_projection_axes"]

#: The choices of `reach.solve`'s `outputs`
OUTPUTS = ("full", "projection")


def check_projection_axes(grid, dims) -> tuple:
    """Two distinct axes of `grid`, in the grid's order.

    Parameters
    ----------
    grid : reach.Grid
        The grid.
    dims : sequence of int
        Two axes of it, in any order.

    Returns
    -------
    tuple of int
        (min(dims), max(dims)).

    Raises
    ------
    SettingsError
        When `dims` are not two distinct axes of the grid.
    """
    try:
        axes = tuple(int(d) for d in dims)
    except (TypeError, ValueError):
        raise SettingsError(f"project_onto must be two axes of the grid, got {dims!r}") from None
    if len(axes) != 2 or axes[0] == axes[1] or any(d < 0 or d >= grid.ndim for d in axes):
        raise SettingsError(f"project_onto must be two distinct axes of a {grid.ndim}-D grid, got {dims!r}")
    return tuple(sorted(axes))


class OutputKeeper:
    """Keeps what a solve returns of each output time, from the solver's padded values.

    Parameters
    ----------
    grid : reach.Grid
        The solve's grid.
    n_times : int
        The number of output times T.
    outputs : {"full", "projection"}
        "full": `values`, shape (T, *grid.shape); "projection": `projection`, shape (T, grid.shape[a],
        grid.shape[b]), the minimum of the values over the axes other than a < b, the two `project_onto` axes.
    project_onto : sequence of int
        The two axes of the projection (only with ``outputs="projection"``).

    Raises
    ------
    SettingsError
        When `outputs` is not one of `OUTPUTS`, or, for a projection, `project_onto` are not two distinct axes of
        the grid.
    """

    def __init__(self, grid, n_times: int, outputs: str, project_onto=(0, 1)):
        if not isinstance(outputs, str) or outputs not in OUTPUTS:
            raise SettingsError(f"outputs must be one of {', '.join(OUTPUTS)}, got {outputs!r}")
        self.shape = tuple(grid.shape)
        self.zero = np.zeros(grid.ndim, dtype=np.int64)
        self.gshape = np.array(grid.shape, dtype=np.int64)
        self.values = self.projection = self.scratch = self.dims = None
        if outputs == "full":  # `project_onto` plays no part (a 1-D grid has no two axes)
            self.values = np.empty((n_times,) + self.shape)
            return
        self.dims = check_projection_axes(grid, project_onto)
        self.others = tuple(d for d in range(grid.ndim) if d not in self.dims)
        self.projection = np.empty((n_times, self.shape[self.dims[0]], self.shape[self.dims[1]]))
        # the minimum over the trailing axes in one pass over the padded values; any other axes via a copy
        self.trailing = self.dims == (0, 1) and grid.ndim > 2
        if self.others and not self.trailing:
            self.scratch = np.empty(self.shape)

    def keep(self, k: int, Vf: np.ndarray, strides: np.ndarray) -> bool:
        """Keep output k from the solver's padded values.

        Parameters
        ----------
        k : int
            The index of the output time.
        Vf : numpy.ndarray
            The padded values, flat (`reach.schemes` layout).
        strides : numpy.ndarray of int64, shape (ndim,)
            Their strides, in elements.

        Returns
        -------
        bool
            Whether every value on the grid is finite.
        """
        if self.values is not None:
            return box_copy_finite(Vf, strides, self.zero, self.gshape, self.values[k].reshape(-1))
        if self.trailing:
            return box_min_finite(Vf, strides, self.zero, self.gshape, 2, self.projection[k].reshape(-1))
        if not self.others:  # a 2-D grid: the projection is the values
            return box_copy_finite(Vf, strides, self.zero, self.gshape, self.projection[k].reshape(-1))
        finite = box_copy_finite(Vf, strides, self.zero, self.gshape, self.scratch.reshape(-1))
        self.projection[k] = self.scratch.min(axis=self.others)
        return finite


class SolveAgain:
    """The full values of a projection-only solve, by solving again: ``SolveAgain(system, grid, l0, times,
    settings)()`` is ``reach.solve(system, grid, l0, times, settings).values`` (a picklable callable, unlike a
    closure, so that a projection-only `reach.Solution` pickles)."""

    def __init__(self, system, grid, initial_values, times, settings):
        self.args = (system, grid, initial_values, times, settings)

    def __call__(self) -> np.ndarray:
        from .solver import solve  # solver imports this module

        return solve(*self.args).values
