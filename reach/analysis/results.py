"""The results of the analysis: observation sequences (BeliefPath), value data (HJValues), and BeliefTimes."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..grid import Grid
from .closed_form import ClosedFormTimes


@dataclass
class BeliefPath:
    """An observation sequence and the belief it produces.

    times (N,) s; headings (N,) rad (heading held from times[i] to times[i + 1]; the last is repeated);
    positions (N, 2) m (None for a 1-D belief analysis, where the position does not matter); beliefs (N, K)
    ordered by λ; q (N,) = P(λ*); reached_at: the time (s) q first reaches the target along this path (inf if
    not before its end).
    """

    kind: str
    times: np.ndarray
    headings: np.ndarray
    beliefs: np.ndarray
    q: np.ndarray
    positions: np.ndarray | None
    reached_at: float

    def __repr__(self):
        return (f"BeliefPath({self.kind}, {len(self.times)} samples over {self.times[-1]:.3g} s, "
                f"reached_at={self.reached_at:.4g} s, headings in [{np.min(self.headings):.3g}, "
                f"{np.max(self.headings):.3g}] rad)")


@dataclass
class HJValues:
    """HJ value data of one computation (control "max" for t_min, "min" for t_max), for plotting and checks.

    grid: the grid (1-D over q, or (x, y, q)); times (T,) s of the stored `values` (T, *grid.shape) (every output
    time for a 1-D problem, a few snapshots for the joint one; W(τ, z) <= 0 where the target is reached by τ);
    arrival (grid.shape): the first τ at which each state is in the tube, i.e. the minimum ("max" control) or the
    maximum ("min") time to the target from that state, inf where not within the computed horizon;
    final: W at the last computed time; point_values: W(τ, z0) at every output time `point_times`.
    """

    control: str
    grid: Grid
    times: np.ndarray
    values: np.ndarray
    arrival: np.ndarray
    final: np.ndarray
    final_time: float
    point_times: np.ndarray
    point_values: np.ndarray
    stats: dict = field(default_factory=dict)


@dataclass
class BeliefTimes:
    """The answer of `analyze_belief_times`.

    Parameters
    ----------
    t_min : float
        Soonest time the belief P(λ*) reaches the target, s; inf where it is not reached within the horizon.
    t_max : float
        Latest time, s; inf where it may not be reached within the horizon.
    reason_min : str or None
        Why `t_min` is infinite (None when finite).
    reason_max : str or None
        Why `t_max` is infinite (None when finite).
    fastest : BeliefPath
        The observation sequence realising `t_min`.
    slowest : BeliefPath
        The observation sequence realising `t_max`.
    values_fast : HJValues
        HJ value data of the t_min computation.
    values_slow : HJValues
        HJ value data of the t_max computation.
    closed_form : ClosedFormTimes or None
        The closed-form answer when the policy does not depend on the position.
    method : str
        "belief" (1-D in q) or "joint" ((x, y, q)).
    true_lambda : int
        Index of λ*.
    label : str
        Label of λ*.
    prior : numpy.ndarray, shape (2,)
        The belief at the start.
    target : float
        The belief P(λ*) to reach.
    delta : float
        Density threshold, 1/rad.
    gamma : float
        Observation rate, 1/s.
    horizon : float
        How long was looked, s.
    position : numpy.ndarray, shape (2,)
        Start of the person, m.
    grid : Grid
        The grid of the computation.
    stats : dict
        Timings (s: "setup_s", "solve_s", "paths_s", "wall_s") and solver steps.
    """

    t_min: float
    t_max: float
    reason_min: str | None
    reason_max: str | None
    fastest: BeliefPath
    slowest: BeliefPath
    values_fast: HJValues
    values_slow: HJValues
    closed_form: ClosedFormTimes | None
    method: str
    true_lambda: int
    label: str
    prior: np.ndarray
    target: float
    delta: float
    gamma: float
    horizon: float
    position: np.ndarray
    grid: Grid
    stats: dict = field(default_factory=dict)

    def plot(self, path=None, **kwargs):
        """The belief over time along both sequences with the target line.

        Parameters
        ----------
        path : str or os.PathLike, optional
            Also save the figure there (PNG or any format matplotlib knows).
        **kwargs
            Passed to `reach.analysis_plots.plot_belief_times` (ax, headings, closed_form).

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from ..analysis_plots import plot_belief_times
        return plot_belief_times(self, path=path, **kwargs)

    def summary(self) -> str:
        """A text summary.

        Returns
        -------
        str
            A few lines: the times, their sequences and (when there is one) the closed form.
        """
        def fmt(t):
            return "inf" if not np.isfinite(t) else f"{t:.4g} s"

        lines = [f"belief P(λ*={self.true_lambda}, {self.label}) from {self.prior[self.true_lambda]:g} to "
                 f"{self.target:g}, δ = {self.delta:g} 1/rad, gamma = {self.gamma:g} 1/s ({self.method}, "
                 f"grid {self.grid.shape})",
                 f"  t_min = {fmt(self.t_min)}" + (f"  ({self.reason_min})" if self.reason_min else ""),
                 f"  t_max = {fmt(self.t_max)}" + (f"  ({self.reason_max})" if self.reason_max else "")]
        for p in (self.fastest, self.slowest):
            lines.append(f"  {p.kind}: headings {np.degrees(p.headings[0]):.4g} deg at t=0 "
                         f"(range {np.degrees(np.min(p.headings)):.4g} to {np.degrees(np.max(p.headings)):.4g} deg), "
                         f"path reaches the target at {fmt(p.reached_at)}")
        cf = self.closed_form
        if cf is not None:
            lines.append(f"  closed form: t_min = {fmt(cf.t_min)} (u = {np.degrees(cf.heading_fast):.4g} deg, "
                         f"r = {cf.ratio_fast:.4g}), t_max = {fmt(cf.t_max)} (u = {np.degrees(cf.heading_slow):.4g} "
                         f"deg, r = {cf.ratio_slow:.4g})")
        return "\n".join(lines)

    def __repr__(self):
        return (f"BeliefTimes(t_min={self.t_min:.4g}, t_max={self.t_max:.4g}, method={self.method!r}, "
                f"grid={self.grid.shape})")
