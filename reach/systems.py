"""Systems for the level-set solver: dynamics z' = f(z, u) with their Hamiltonian and dissipation bounds.

A system is a small class with
- `ndim_min`: the smallest grid dimension it accepts (extra axes are inert: f = 0 along them);
- `dissipation(grid) -> (ndim, *shape)` array (or broadcastable to it): per cell and axis, a bound on
  |dH/dp_i| = max_u |f_i(z, u)|, used for the Lax-Friedrichs dissipation and the CFL step (an axis whose bound
  is zero everywhere is one H does not depend on: the solver skips its derivatives and passes p_i = 0);
- `hamiltonian(grid, box, t, p) -> H`: H(z, p) = max_u p . f(z, u) (or min_u with `control="min"`) for the
  cells of `box` (a tuple of slices into the grid), p of shape (ndim, *box_shape);
- optionally `hamiltonian_cells(grid, cells, t, p) -> H (n,)`: the same at scattered cells (flat C-order grid
  indices `cells` (n,), p of shape (ndim, n)), used by the narrow band; the base class evaluates it through
  `hamiltonian` on the cells' bounding box;
- where it has one, `optimal_control(z, p)`.
Adding a system never means editing the solver.
"""
from __future__ import annotations

import numpy as np

from .errors import ReachError


class System:
    """Base class of the systems the level-set solver integrates: dynamics z' = f(z, u) with their Hamiltonian
    and dissipation bounds.

    A subclass sets `ndim_min` (the smallest grid dimension it accepts) and `control` ("max": the set reachable
    with some control; "min": reachable whatever the control), and implements `dissipation` and `hamiltonian`;
    `hamiltonian_cells` and `optimal_control` are optional. See the module docstring for the interface. Adding a
    system never means editing the solver.
    """

    ndim_min = 1
    control = "max"

    def _check_control(self, control):
        if control not in ("max", "min"):
            raise ReachError(f"control must be 'max' (reach with some control) or 'min' (with every control), "
                             f"got {control!r}")
        return control

    def check_grid(self, grid):
        """Check that a grid has enough dimensions for this system.

        Parameters
        ----------
        grid : reach.Grid
            The grid of a solve.

        Raises
        ------
        ReachError
            When `grid.ndim` is smaller than `ndim_min`.
        """
        if grid.ndim < self.ndim_min:
            raise ReachError(f"{type(self).__name__} needs a grid of at least {self.ndim_min} dimensions, "
                             f"got {grid.ndim}")

    def dissipation(self, grid):  # pragma: no cover - interface
        """Per cell and axis, a bound on |dH/dp_i| = max_u |f_i(z, u)|, used for the Lax-Friedrichs dissipation and
        the CFL time step.

        An axis whose bound is zero everywhere is one H does not depend on: the solver skips its derivatives and
        passes p_i = 0.

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve.

        Returns
        -------
        numpy.ndarray of float, shape (grid.ndim, *grid.shape) or broadcastable to it
            The bounds (grid units per second).
        """
        raise NotImplementedError

    def hamiltonian(self, grid, box, t, p):  # pragma: no cover - interface
        """H(z, p) = max_u p . f(z, u) (or min_u with `control="min"`) on the cells of `box`.

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve.
        box : tuple of slice
            The cells: one slice per grid axis; `box_shape` is the shape they select.
        t : float
            Time (s).
        p : numpy.ndarray of float, shape (grid.ndim, *box_shape)
            Costates (spatial gradients of the value function) at the cells.

        Returns
        -------
        numpy.ndarray of float, shape box_shape
            The Hamiltonian (value units per second).
        """
        raise NotImplementedError

    def hamiltonian_cells(self, grid, cells, t, p):
        """H at scattered cells, used by the narrow band.

        Evaluated through `hamiltonian` on the cells' bounding box unless a system overrides it.

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve.
        cells : numpy.ndarray of int, shape (n,)
            Flat C-order grid indices.
        t : float
            Time (s).
        p : numpy.ndarray of float, shape (grid.ndim, n)
            Costates at the cells.

        Returns
        -------
        numpy.ndarray of float, shape (n,)
            The Hamiltonian at each cell (value units per second).
        """
        from .solver import hamiltonian_on_cells
        return hamiltonian_on_cells(self, grid, cells, t, p)


def _positive(name, value):
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise ReachError(f"{name} must be a positive number, got {value}")
    return value


class ConstantSpeedHuman(System):
    """A planar point moving at `speed` (m/s) in any heading: x' = speed (cos u, sin u), u free.

    Axes 0 and 1 of the grid are the position (metres); further axes are inert.
    H(z, p) = speed |(p_0, p_1)| for `control="max"`, and -speed |(p_0, p_1)| for "min".

    Parameters
    ----------
    speed : float
        The speed (m/s), positive and finite.
    control : str, optional
        "max" (default): the set reachable with some heading; "min": reachable whatever the heading.

    Raises
    ------
    ReachError
        When `speed` is not a positive number or `control` is neither "max" nor "min".
    """

    ndim_min = 2

    def __init__(self, speed: float, control: str = "max"):
        self.speed = _positive("speed", speed)
        self.control = self._check_control(control)

    def dissipation(self, grid):
        """Bounds on |dH/dp_i| = max_u |f_i(z, u)| per axis: `speed` on axes 0 and 1, 0 on the others.

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve (at least 2-D).

        Returns
        -------
        numpy.ndarray of float, shape (grid.ndim, 1, ..., 1)
            Broadcastable to (grid.ndim, *grid.shape); velocity bounds (grid units per second, m/s on the
            position axes).
        """
        a = np.zeros((grid.ndim,) + (1,) * grid.ndim)
        a[0] = a[1] = self.speed
        return a

    def hamiltonian(self, grid, box, t, p):
        """H(z, p) = speed |(p_0, p_1)| ("max"), or -speed |(p_0, p_1)| ("min"), on the cells of `box`.

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve.
        box : tuple of slice or None
            The cells (slices into the grid); unused, since H does not depend on the position.
        t : float
            Time (s); unused (the dynamics are time-invariant).
        p : numpy.ndarray of float, shape (grid.ndim, *box_shape)
            Costates (spatial gradients of the value function).

        Returns
        -------
        numpy.ndarray of float, shape box_shape
            The Hamiltonian (value units per second).
        """
        h = p[0] * p[0]
        h += p[1] * p[1]
        np.sqrt(h, out=h)  # np.hypot is ~8x slower here, and |p| cannot overflow for level-set gradients
        h *= self.speed if self.control == "max" else -self.speed
        return h

    def hamiltonian_cells(self, grid, cells, t, p):
        """H at scattered cells, as `hamiltonian` (H does not depend on the position).

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve.
        cells : numpy.ndarray of int, shape (n,)
            Flat C-order grid indices; unused here.
        t : float
            Time (s); unused.
        p : numpy.ndarray of float, shape (grid.ndim, n)
            Costates at the cells.

        Returns
        -------
        numpy.ndarray of float, shape (n,)
            The Hamiltonian at each cell (value units per second).
        """
        return self.hamiltonian(grid, None, t, p)  # H does not depend on the position

    def optimal_control(self, z, p):
        """Heading (rad) of the extremal control for costate p.

        Parameters
        ----------
        z : array_like
            State; unused (the control does not depend on it).
        p : array_like of float, shape (..., >= 2)
            Costates; components 0 and 1 are the position ones.

        Returns
        -------
        numpy.ndarray of float, shape (...)
            atan2(p_1, p_0) (rad) for "max", that plus pi for "min".
        """
        p = np.asarray(p, float)
        u = np.arctan2(p[..., 1], p[..., 0])
        return u if self.control == "max" else u + np.pi

    def __repr__(self):
        return f"ConstantSpeedHuman(speed={self.speed})"


class DubinsCarSystem(System):
    """The Hamilton-Jacobi system of a Dubins car (for level-set solves; the robot is `safeplan.DubinsCar`):
    x' = v cos th, y' = v sin th, th' = w with |w| <= omega_max (rad/s), v fixed (m/s).

    Axes (x, y, heading); the heading axis should be periodic (lo=-pi, hi=pi). Further axes are inert.
    H(z, p) = v (p_x cos th + p_y sin th) + omega_max |p_th| (control "max"; the turn term is subtracted for
    "min").

    Parameters
    ----------
    speed : float
        The forward speed v (m/s), positive and finite.
    omega_max : float
        The largest turn rate (rad/s), positive and finite.
    control : str, optional
        "max" (default): reachable with some turn rate; "min": reachable whatever the turn rate.

    Raises
    ------
    ReachError
        When `speed` or `omega_max` is not a positive number or `control` is neither "max" nor "min".
    """

    ndim_min = 3

    def __init__(self, speed: float, omega_max: float, control: str = "max"):
        self.speed = _positive("speed", speed)
        self.omega_max = _positive("omega_max", omega_max)
        self.control = self._check_control(control)

    def _theta(self, grid, box):
        th = grid.axes[2][box[2]]
        return th.reshape((1, 1, -1) + (1,) * (grid.ndim - 3))

    def dissipation(self, grid):
        """Bounds on |dH/dp_i|: v |cos th| on x, v |sin th| on y, omega_max on the heading, 0 on further axes.

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve (at least 3-D, axis 2 the heading in rad).

        Returns
        -------
        numpy.ndarray of float, shape (grid.ndim, 1, 1, n_th, 1, ..., 1)
            Broadcastable to (grid.ndim, *grid.shape), n_th = grid.shape[2]; m/s on x and y, rad/s on the heading.
        """
        th = grid.axes[2].reshape((1, 1, -1) + (1,) * (grid.ndim - 3))
        a = np.zeros((grid.ndim,) + (1, 1, grid.shape[2]) + (1,) * (grid.ndim - 3))
        a[0] = self.speed * np.abs(np.cos(th))
        a[1] = self.speed * np.abs(np.sin(th))
        a[2] = self.omega_max
        return a

    def hamiltonian_cells(self, grid, cells, t, p):
        """H at scattered cells: v (p_x cos th + p_y sin th) +/- omega_max |p_th| with th the cells' headings.

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve.
        cells : numpy.ndarray of int, shape (n,)
            Flat C-order grid indices.
        t : float
            Time (s); unused (the dynamics are time-invariant).
        p : numpy.ndarray of float, shape (grid.ndim, n)
            Costates at the cells.

        Returns
        -------
        numpy.ndarray of float, shape (n,)
            The Hamiltonian at each cell (value units per second).
        """
        inner = int(np.prod(grid.shape[3:]))
        th = grid.axes[2][(np.asarray(cells) // inner) % grid.shape[2]]
        drift = self.speed * (p[0] * np.cos(th) + p[1] * np.sin(th))
        turn = self.omega_max * np.abs(p[2])
        return drift + turn if self.control == "max" else drift - turn

    def hamiltonian(self, grid, box, t, p):
        """H(z, p) = v (p_x cos th + p_y sin th) +/- omega_max |p_th| on the cells of `box` ("+" for "max").

        Parameters
        ----------
        grid : reach.Grid
            The grid of the solve.
        box : tuple of slice
            The cells: one slice per grid axis; `box_shape` is the shape they select.
        t : float
            Time (s); unused (the dynamics are time-invariant).
        p : numpy.ndarray of float, shape (grid.ndim, *box_shape)
            Costates at the cells.

        Returns
        -------
        numpy.ndarray of float, shape box_shape
            The Hamiltonian (value units per second).
        """
        th = self._theta(grid, box)
        drift = self.speed * (p[0] * np.cos(th) + p[1] * np.sin(th))
        turn = self.omega_max * np.abs(p[2])
        return drift + turn if self.control == "max" else drift - turn

    def optimal_control(self, z, p):
        """Turn rate (rad/s) of the extremal control for costate p.

        Parameters
        ----------
        z : array_like
            State; unused (the control does not depend on it).
        p : array_like of float, shape (..., >= 3)
            Costates; component 2 is the heading one.

        Returns
        -------
        numpy.ndarray of float, shape (...)
            omega_max sign(p_th) for "max", -omega_max sign(p_th) for "min" (0 where p_th = 0).
        """
        s = np.sign(np.asarray(p, float)[..., 2])
        return self.omega_max * (s if self.control == "max" else -s)

    def __repr__(self):
        return f"DubinsCarSystem(speed={self.speed}, omega_max={self.omega_max})"



def deprecated_name(module: str, name: str):
    """The object an old name of `module` stands for, with a DeprecationWarning: 'DubinsCar' ->
    `DubinsCarSystem` (kept for one release). AttributeError for any other name."""
    if name == "DubinsCar":
        import warnings
        warnings.warn(f"{module}.DubinsCar is deprecated; use reach.DubinsCarSystem (the HJ system; the robot is "
                      f"safeplan.DubinsCar)", DeprecationWarning, stacklevel=3)
        return DubinsCarSystem
    raise AttributeError(f"module {module!r} has no attribute {name!r}")


def __getattr__(name):
    return deprecated_name(__name__, name)
