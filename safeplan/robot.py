"""The robot: a Dubins car with a disk footprint, integrated exactly under piecewise-constant controls.

State (x, y, heading): metres, metres, radians (world frame, heading measured from +x, counter-clockwise).
Controls (v, omega): speed in [0, v_max] m/s and turn rate in [-omega_max, omega_max] rad/s.
Dynamics: x' = v cos(heading), y' = v sin(heading), heading' = omega.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import PlannerError


def _positive_finite(name: str, value, allow_zero: bool = False) -> float:
    """`value` as a float, or a PlannerError naming `name` if it is not finite and positive."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise PlannerError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        kind = "non-negative" if allow_zero else "positive"
        raise PlannerError(f"{name} must be finite and {kind}, got {value!r}")
    return value


def wrap_angle(angle):
    """Angles (radians, any shape) wrapped to [-pi, pi)."""
    return (np.asarray(angle, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def arc_displacement(heading, v, omega, duration):
    """Exact displacement of a Dubins car holding (v, omega) for `duration` seconds from `heading`.

    All arguments broadcast together (radians, m/s, rad/s, s). Returns (dx, dy, dheading) in metres,
    metres, radians. Along an arc the chord has length v T sinc(omega T / 2) and points along the mean
    heading heading + omega T / 2; written with sinc the formula is exact and stable as omega -> 0
    (the straight line is its limit, not a special case).
    """
    heading = np.asarray(heading, dtype=float)
    turn = np.asarray(omega, dtype=float) * duration
    chord = np.asarray(v, dtype=float) * duration * np.sinc(turn / (2 * np.pi))  # np.sinc(u) = sin(pi u)/(pi u)
    mid = heading + turn / 2
    return chord * np.cos(mid), chord * np.sin(mid), turn


@dataclass(frozen=True)
class DubinsCar:
    """A unicycle that only drives forward: speed v in [0, v_max] (m/s), |omega| <= omega_max (rad/s).

    State (x, y, heading) in m, m, rad; controls (v, omega) in m/s, rad/s; x' = v cos(heading),
    y' = v sin(heading), heading' = omega, integrated exactly under piecewise-constant controls.

    Parameters
    ----------
    v_max : float
        Top speed, m/s, > 0.
    omega_max : float
        Largest turn rate, rad/s, > 0.
    radius : float
        Radius of the disk footprint used by every collision check, m, >= 0.
    dt : float
        Control period of the real robot (the period at which a closed loop applies controls), s, > 0.

    Raises
    ------
    PlannerError
        When a value is not a finite number in range (the message names it).
    """

    v_max: float = 0.6
    omega_max: float = 1.1
    radius: float = 0.2
    dt: float = 0.05

    def __post_init__(self):
        object.__setattr__(self, "v_max", _positive_finite("v_max", self.v_max))
        object.__setattr__(self, "omega_max", _positive_finite("omega_max", self.omega_max))
        object.__setattr__(self, "radius", _positive_finite("radius", self.radius, allow_zero=True))
        object.__setattr__(self, "dt", _positive_finite("dt", self.dt))

    # -- validation -------------------------------------------------------------------------------
    def check_state(self, state, with_speed: bool = False) -> np.ndarray:
        """A state, checked.

        Parameters
        ----------
        state : array_like, shape (3,) or (4,)
            (x m, y m, heading rad), or (x, y, heading, speed m/s) when `with_speed`.
        with_speed : bool
            Whether the state carries the speed.

        Returns
        -------
        numpy.ndarray, shape (3,) or (4,)
            The state as a float64 copy.

        Raises
        ------
        PlannerError
            For a wrong shape, a non-finite entry or a speed outside [0, v_max].
        """
        n = 4 if with_speed else 3
        what = "(x, y, heading, speed)" if with_speed else "(x, y, heading)"
        try:
            arr = np.asarray(state, dtype=float)
        except (TypeError, ValueError):
            raise PlannerError(f"state must be {what} numbers, got {state!r}") from None
        if arr.shape != (n,):
            raise PlannerError(f"state must have shape ({n},) = {what}, got shape {arr.shape}: {state!r}")
        if not np.all(np.isfinite(arr)):
            raise PlannerError(f"state must be finite, got {arr.tolist()}")
        if with_speed and not (0.0 <= arr[3] <= self.v_max * (1 + 1e-9)):
            raise PlannerError(f"state speed must lie in [0, v_max={self.v_max}] m/s, got {arr[3]!r}")
        return arr.copy()

    def check_controls(self, controls, tol: float = 1e-9) -> np.ndarray:
        """Controls, checked against the limits.

        Parameters
        ----------
        controls : array_like, shape (N, 2) or (2,)
            (v m/s, omega rad/s) rows; one row may be given as a (2,) array.
        tol : float
            Relative tolerance allowed on the limits for rounding.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            The controls as a float64 copy.

        Raises
        ------
        PlannerError
            Naming the first row that is not finite or is outside v in [0, v_max], |omega| <= omega_max.
        """
        try:
            arr = np.asarray(controls, dtype=float)
        except (TypeError, ValueError):
            raise PlannerError(f"controls must be (v, omega) numbers, got {controls!r}") from None
        if arr.ndim == 1 and arr.shape == (2,):
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise PlannerError(f"controls must have shape (N, 2) = (v, omega) rows, got shape {arr.shape}")
        bad = ~np.all(np.isfinite(arr), axis=1)
        bad |= (arr[:, 0] < -tol * self.v_max) | (arr[:, 0] > self.v_max * (1 + tol))
        bad |= np.abs(arr[:, 1]) > self.omega_max * (1 + tol)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise PlannerError(f"control {k} = {arr[k].tolist()} violates v in [0, {self.v_max}] m/s, "
                               f"|omega| <= {self.omega_max} rad/s (or is not finite)")
        return arr.copy()

    def clip_controls(self, controls) -> np.ndarray:
        """Controls clipped to the limits.

        Parameters
        ----------
        controls : array_like, shape (N, 2) or (2,)
            (v m/s, omega rad/s) rows.

        Returns
        -------
        numpy.ndarray, shape (N, 2)
            A copy with v in [0, v_max] and |omega| <= omega_max.
        """
        arr = np.array(controls, dtype=float).reshape(-1, 2)
        arr[:, 0] = np.clip(arr[:, 0], 0.0, self.v_max)
        arr[:, 1] = np.clip(arr[:, 1], -self.omega_max, self.omega_max)
        return arr

    # -- integration ------------------------------------------------------------------------------
    def step(self, state, control, duration: float | None = None) -> np.ndarray:
        """The state after holding one control, exactly.

        Parameters
        ----------
        state : array_like, shape (3,)
            (x m, y m, heading rad).
        control : array_like, shape (2,)
            (v m/s, omega rad/s), within the limits.
        duration : float, optional
            How long the control is held, s, >= 0; default `dt`.

        Returns
        -------
        numpy.ndarray, shape (3,)
            The new (x, y, heading); the heading is not wrapped.

        Raises
        ------
        PlannerError
            When the state, control or duration is invalid.
        """
        x = self.check_state(state)
        u = self.check_controls(control)[0]
        duration = self.dt if duration is None else _positive_finite("duration", duration, allow_zero=True)
        dx, dy, dth = arc_displacement(x[2], u[0], u[1], duration)
        return np.array([x[0] + dx, x[1] + dy, x[2] + dth])

    def rollout(self, state, controls, dt=None) -> np.ndarray:
        """The states reached by holding each of N controls for its step, exactly.

        Parameters
        ----------
        state : array_like, shape (3,)
            Start (x m, y m, heading rad).
        controls : array_like, shape (N, 2)
            (v m/s, omega rad/s) rows, within the limits.
        dt : float or array_like, shape (N,), optional
            One step length for all controls or one per control, s, >= 0; default `self.dt`.

        Returns
        -------
        numpy.ndarray, shape (N+1, 3)
            The start and the state after each step. Headings are not wrapped (they stay continuous along the
            trajectory).

        Raises
        ------
        PlannerError
            When the state, controls or step lengths are invalid.
        """
        x0 = self.check_state(state)
        u = self.check_controls(controls)
        steps = np.broadcast_to(np.asarray(self.dt if dt is None else dt, dtype=float), (len(u),))
        if not np.all(np.isfinite(steps)) or np.any(steps < 0):
            raise PlannerError(f"step lengths dt must be finite and non-negative, got {dt!r}")
        return rollout_unchecked(x0, u, steps)

    def footprint(self, x: float, y: float):
        """The robot's disk at a position.

        Parameters
        ----------
        x : float
            Position, m.
        y : float
            Position, m.

        Returns
        -------
        shapely.Polygon
            The disk of radius `radius` (m) around (x, y): a polygon of 32 segments per quarter circle
            circumscribed about it (`reach.circumscribed.circumscribed_disk`), so it contains the whole disk.
        """
        from reach.circumscribed import circumscribed_disk
        return circumscribed_disk((x, y), self.radius)


def rollout_unchecked(state, controls, steps) -> np.ndarray:
    """`DubinsCar.rollout` without input checks: state (3,), controls (N, 2), steps (N,) seconds -> (N+1, 3)."""
    u = np.asarray(controls, dtype=float).reshape(-1, 2)
    steps = np.asarray(steps, dtype=float).reshape(-1)
    out = np.empty((len(u) + 1, 3))
    out[0] = state[:3]
    headings = state[2] + np.concatenate([[0.0], np.cumsum(u[:, 1] * steps)])
    dx, dy, _ = arc_displacement(headings[:-1], u[:, 0], u[:, 1], steps)
    out[1:, 0] = state[0] + np.cumsum(dx)
    out[1:, 1] = state[1] + np.cumsum(dy)
    out[:, 2] = headings
    return out


def states_along(state, controls, steps, offsets, index) -> np.ndarray:
    """Exact states (M, 3) at `offsets[m]` seconds into step `index[m]` of a piecewise-constant rollout.

    `state` is the start (3,), `controls` (N, 2), `steps` (N,) seconds; `index` (M,) ints in [0, N) and
    `offsets` (M,) in [0, steps[index]]. Used for dense resampling between plan samples.
    """
    knots = rollout_unchecked(state, controls, steps)
    index = np.asarray(index, dtype=int)
    start = knots[index]
    u = np.asarray(controls, dtype=float)[index]
    dx, dy, dth = arc_displacement(start[:, 2], u[:, 0], u[:, 1], np.asarray(offsets, dtype=float))
    return np.column_stack([start[:, 0] + dx, start[:, 1] + dy, start[:, 2] + dth])


def execute_plan(car: "DubinsCar", state, plan, t0: float, t1: float):
    """Hold a plan's controls from t0 to t1 (s) with the exact Dubins arcs of `car`.

    Parameters
    ----------
    car : DubinsCar
        The robot (its v_max, omega_max and log step dt).
    state : array_like, shape (4,)
        (x m, y m, heading rad, speed m/s) at t0.
    plan : safeplan.Plan
        Anything with `times` (s) and `control_at(t) -> (v m/s, omega rad/s)`; controls are clamped to the car's
        bounds.
    t0, t1 : float
        The stretch to execute, s.

    Returns
    -------
    times : list of float
        Every car.dt from t0 to t1 and every plan time inside.
    states : list of numpy.ndarray, shape (4,)
        The exact state at each of those times.
    controls : list of numpy.ndarray, shape (2,)
        The control held over each interval (one fewer than times).
    """
    n = max(1, int(math.ceil((t1 - t0) / car.dt - 1e-9)))
    grid = t0 + (t1 - t0) * np.arange(n + 1) / n
    pt = np.asarray(plan.times, dtype=float)
    grid = np.unique(np.concatenate([grid, pt[(pt > t0 + 1e-9) & (pt < t1 - 1e-9)]]))
    xs = [np.asarray(state, dtype=float).copy()]
    us = []
    x = xs[0]
    for a, b in zip(grid[:-1], grid[1:]):
        u = np.asarray(plan.control_at(a), dtype=float)
        u[0] = min(max(u[0], 0.0), car.v_max)
        u[1] = min(max(u[1], -car.omega_max), car.omega_max)
        dx, dy, dth = arc_displacement(x[2], u[0], u[1], b - a)
        x = np.array([x[0] + dx, x[1] + dy, x[2] + dth, u[0]])
        xs.append(x)
        us.append(u)
    return list(grid), xs, us


def truncate_log(times: list, states: list, controls: list, t_end: float, i0: int) -> None:
    """Cut a log of (times, states, controls) in place at t_end (s), inside the stretch that starts at index i0,
    ending on the exact state at t_end (the arc of the control held there)."""
    j = int(np.searchsorted(np.asarray(times), t_end, side="left"))
    j = max(j, i0 + 1)
    if j >= len(times):
        return
    a = times[j - 1]
    x = states[j - 1]
    u = controls[j - 1]
    dx, dy, dth = arc_displacement(x[2], u[0], u[1], t_end - a)
    del times[j:]
    del states[j:]
    del controls[j - 1:]
    if t_end - a > 1e-12:       # else t_end is the logged time a
        times.append(t_end)
        states.append(np.array([x[0] + dx, x[1] + dy, x[2] + dth, u[0]]))
        controls.append(u)
