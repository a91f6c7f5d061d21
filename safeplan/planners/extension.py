"""Predictions over the whole planning horizon: an occupancy that ends before the plan does is extended by
carrying its last sets' motion and growth on, instead of holding its last set.

A planner looks `horizon` seconds ahead (3 s by default) while a prediction may end sooner (1.6 s for the
calibrated recorded-data predictors). Holding the last set after its end (`safeplan.plan.set_at`) plans the
tail of the horizon against a set smaller than where the person can be then: a walker at 1.5 m/s is up to
2 m beyond their 1.6 s set at 3 s. A plan verified that way may end driving into the person's path, and the
next replan, whose prediction reaches 0.5 s further, finds no plan left (no contingency).

`extend_occupancy` adds output times after the occupancy's end, one output step apart (the step of its last
two sets, dt; the last one partial), up to a given time. With S1, S2 its last two sets, d the displacement of their centroids
and g the Hausdorff distance between S1 translated by d and S2 (so S2 lies inside S1 + d grown by g: how far
the set's boundary moved beyond the translation over one step), the set j steps after the end is

    E_j = (union over s in [0, j] of (S2 + s d)) grown by j g,

the last set swept along the motion it had and grown at the rate it grew (j fractional for a partial step;
the sweep is the union of copies at most `SWEEP_SPACING` metres apart, grown by half that spacing more, which
contains the exact sweep). Every
E_j contains S2 (s = 0), so the extended occupancy is never smaller than holding the last set: the
extension can only make a plan more careful, never admit a plan the held set rejects. It is an
extrapolation, not a guarantee (the person may turn); the predictor's own sets are used as they are up to
its end. An occupancy with one set, an empty last set, or one that already reaches the plan's end is
returned unchanged; `truncated_from` is kept.

The planners (`ExtendsPredictions`, `beyond_prediction="extend"`) extend each occupancy by `extend_by`
seconds past its end (0.5 s by default: the closed loop's replan period, the stretch the next replan's
prediction covers; inf: to the plan's end) and hold the last extended set after that.
"""
from __future__ import annotations

import math

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry.base import BaseGeometry

from reach import Occupancy

#: m: the largest gap between the translated copies that make a sweep (the copies are grown by half of it)
SWEEP_SPACING = 0.1


def swept(geom: BaseGeometry, shift, grow: float, spacing: float = SWEEP_SPACING) -> BaseGeometry:
    """A polygon containing every copy of `geom` translated by s * shift, s in [0, 1], grown by `grow`.

    Parameters
    ----------
    geom : shapely.geometry.base.BaseGeometry
        The set (m).
    shift : array_like of float, shape (2,)
        The whole translation (m).
    grow : float
        The growth (m), >= 0.
    spacing : float, optional
        The largest distance (m) between neighbouring copies; the result is grown by spacing / 2 more.

    Returns
    -------
    shapely.geometry.base.BaseGeometry
        The union of the copies, grown (m).
    """
    shift = np.asarray(shift, dtype=float)
    length = math.hypot(*shift)
    n = max(1, math.ceil(length / spacing))
    copies = [shapely.affinity.translate(geom, *(shift * k / n)) for k in range(n + 1)]
    pad = 0.5 * length / n if length > 0 else 0.0
    union = shapely.union_all(copies)
    return union.buffer(grow + pad) if grow + pad > 0 else union


def last_motion(occ: Occupancy) -> tuple[np.ndarray, float, float] | None:
    """(d, g, dt) of the occupancy's last two sets (module docstring): the centroid displacement d (m, (2,)),
    the growth beyond it g (m) and the output step dt (s); None with fewer than two sets or an empty one."""
    if len(occ.times) < 2:
        return None
    s1, s2 = occ.sets[-2], occ.sets[-1]
    if s1.is_empty or s2.is_empty:
        return None
    d = np.asarray(s2.centroid.coords[0]) - np.asarray(s1.centroid.coords[0])
    g = float(shapely.hausdorff_distance(shapely.affinity.translate(s1, *d), s2))
    return d, g, float(occ.times[-1] - occ.times[-2])


def extend_occupancy(occ: Occupancy, t_final: float, spacing: float = SWEEP_SPACING) -> Occupancy:
    """The occupancy extended to `t_final` (s) by the last sets' motion and growth (module docstring).

    Parameters
    ----------
    occ : reach.Occupancy
        The prediction (m, s).
    t_final : float
        The time (s) the sets must reach (the plan's end).
    spacing : float, optional
        The sweep's copy spacing (m), `SWEEP_SPACING` by default.

    Returns
    -------
    reach.Occupancy
        `occ` itself when it reaches t_final already (or cannot be extended: one set, an empty last set);
        otherwise its times and sets followed by t_end + j dt, j = 1..ceil((t_final - t_end) / dt), the last
        one at t_final (j fractional there), with the sets E_j, and the same `truncated_from`.
    """
    if occ.t_end >= t_final - 1e-9:
        return occ
    motion = last_motion(occ)
    if motion is None:
        return occ
    d, g, dt = motion
    span = (t_final - occ.t_end) / dt            # output steps to add, the last one possibly partial
    m = math.ceil(span - 1e-9)
    steps = np.minimum(np.arange(1, m + 1, dtype=float), span)
    last = occ.sets[-1]
    extra = [swept(last, j * d, j * g, spacing) for j in steps]
    times = np.concatenate([occ.times, occ.t_end + dt * steps])
    return Occupancy(times, list(occ.sets) + extra, occ.truncated_from)


def extend_all(humans, t_final: float, extend_by: float = math.inf):
    """Each `reach.Occupancy` in `humans` (a sequence, or a single one) extended to min(`t_final`, its end +
    `extend_by`) (s); anything else is passed on unchanged (the planner's validation names it)."""
    if isinstance(humans, Occupancy):
        humans = [humans]
    return [extend_occupancy(h, min(t_final, h.t_end + extend_by)) if isinstance(h, Occupancy) else h
            for h in humans]


class ExtendsPredictions:
    """Mixin for a `safeplan.plan.Planner`: what the plan is checked against after a prediction ends, when it
    ends before the horizon.

    The planner's two constructor parameters of that name (checked by `check_beyond_prediction`):

    Parameters
    ----------
    beyond_prediction : str
        "extend" (default): `plan` carries every occupancy that ends before the plan's end on by its last sets'
        motion and growth for `extend_by` seconds (`extend_occupancy`, never smaller than holding the last set)
        and holds the last extended set after that; "hold": the prediction's last set is held.
    extend_by : float
        How far (s) "extend" carries a prediction on, positive; 0.5 in the shipped planners, the closed loop's
        replan period (the part of the plan the next replan's prediction covers); inf: to the plan's end.
    """

    beyond_prediction: str = "extend"
    extend_by: float = math.inf

    def plan(self, state, goal, obstacles=(), humans=(), t0: float = 0.0):
        """`safeplan.plan.Planner.plan`, with the occupancies extended toward t0 + horizon when
        `beyond_prediction` is "extend" (the module docstring). Parameters, returns and errors as there."""
        if self.beyond_prediction == "extend":
            try:
                t_final = float(t0) + self.horizon
            except (TypeError, ValueError):
                t_final = None          # the planner's validation names the bad t0
            if t_final is not None and math.isfinite(t_final):
                humans = extend_all(humans, t_final, self.extend_by)
        return super().plan(state, goal, obstacles, humans, t0)


BEYOND_PREDICTION = ("extend", "hold")


def check_beyond_prediction(value, extend_by) -> tuple[str, float]:
    """(value, extend_by) checked: `value` one of `BEYOND_PREDICTION`, `extend_by` a positive number of
    seconds (inf allowed); else a PlannerError naming the value."""
    from ..errors import PlannerError
    if value not in BEYOND_PREDICTION:
        raise PlannerError(f"beyond_prediction must be one of {', '.join(BEYOND_PREDICTION)}, got {value!r}")
    try:
        by = float(extend_by)
    except (TypeError, ValueError):
        raise PlannerError(f"extend_by must be a number of seconds, got {extend_by!r}") from None
    if not by > 0:      # also refuses nan
        raise PlannerError(f"extend_by must be positive (s; inf: to the plan's end), got {extend_by!r}")
    return value, by
