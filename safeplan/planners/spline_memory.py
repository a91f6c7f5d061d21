"""The spline planner's previous plan, shifted: one more candidate at every replan.

The closed loop executes a plan for one replan period and asks again. Sampled candidates rarely contain the
rest of the plan just executed, so a planner that re-ranks from scratch can switch between detours on either
side of a person from one replan to the next and make no progress. The rest of the previous plan (its
exact Dubins rollout from the new start time on, then straight on at its last speed and heading) is offered
as a candidate beside the sampled ones and scored and checked like them, so the planner keeps a plan that is
still good and still free.
"""
from __future__ import annotations

import math

import numpy as np


class PreviousPlan:
    """The states (x, y, heading, speed) of the last accepted plan at its times; `shifted` gives its rest.

    Parameters
    ----------
    tolerance : float, optional
        How far (m) the robot may be from the previous plan's position at the new start time for the rest of that
        plan to be offered; default 0.05.
    """

    def __init__(self, tolerance: float = 0.05):
        self.tolerance = float(tolerance)
        self.clear()

    def clear(self) -> None:
        """Forget the previous plan."""
        self.times = None
        self.states = None

    def remember(self, times, states) -> None:
        """Keep a plan's times (N+1,) (s) and states (N+1, 4) (m, m, rad, m/s)."""
        self.times = np.asarray(times, dtype=float).copy()
        self.states = np.asarray(states, dtype=float).copy()

    def shifted(self, state, times) -> np.ndarray | None:
        """World positions (N+1, 2) (m) of the previous plan at `times` (s), or None.

        The previous plan's positions interpolated at the new times and, past its end, straight on from its last
        state at its last speed; None when there is no previous plan, the new start time lies outside it, or the
        robot (`state`, x, y first) is more than `tolerance` from the previous plan's position at that time.

        Parameters
        ----------
        state : array_like of float, shape (>= 2,)
            The robot state now.
        times : numpy.ndarray of float, shape (N+1,)
            The new plan's times (s).

        Returns
        -------
        numpy.ndarray of float, shape (N+1, 2), or None
        """
        if self.times is None:
            return None
        t_old, s_old = self.times, self.states
        times = np.asarray(times, dtype=float)
        if not (t_old[0] - 1e-9 <= times[0] <= t_old[-1] + 1e-9):
            return None
        inside = np.minimum(times, t_old[-1])
        xy = np.column_stack([np.interp(inside, t_old, s_old[:, 0]), np.interp(inside, t_old, s_old[:, 1])])
        if math.hypot(*(xy[0] - np.asarray(state, dtype=float)[:2])) > self.tolerance:
            return None
        last = s_old[-1]
        run = np.maximum(times - t_old[-1], 0.0) * last[3]
        xy[:, 0] += run * math.cos(last[2])
        xy[:, 1] += run * math.sin(last[2])
        xy[0] = np.asarray(state, dtype=float)[:2]
        return xy
