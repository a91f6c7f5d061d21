"""Figures of the prediction analysis (`reach.analyze_belief_times`): the belief over time along the fastest and
the slowest δ-likely observation sequences, with the target line, and the headings that realise them.

matplotlib's object API only (no pyplot state, no GUI backend): works headless, returns the Figure.
"""
from __future__ import annotations

import math

import numpy as np


def plot_belief_times(result, path=None, ax=None, headings: bool = True, closed_form: bool = True):
    """Plot P(λ*) over time for the fastest and the slowest observation sequences of a `BeliefTimes` result.

    The target belief is a horizontal line, t_min and t_max (when finite) vertical ones; with `closed_form` and a
    position-independent model, the closed-form belief curves are drawn dashed under the HJ sequences. With
    `headings`, a second panel shows the heading (degrees) of each sequence over time. ax: draw the belief panel
    on an existing Axes (then no heading panel); path: also save the figure there (PNG or any format matplotlib
    knows). Returns the matplotlib Figure.
    """
    from matplotlib.figure import Figure

    if ax is None:
        fig = Figure(figsize=(9.0, 3.6) if headings else (5.5, 3.6), layout="constrained")
        axes = fig.subplots(1, 2) if headings else [fig.subplots(1, 1)]
        ax_b = axes[0]
        ax_h = axes[1] if headings else None
    else:
        fig, ax_b, ax_h = ax.figure, ax, None
    colours = {"fastest": "tab:blue", "slowest": "tab:red"}
    times = {"fastest": result.t_min, "slowest": result.t_max}
    t_right = 0.0
    for p in (result.fastest, result.slowest):
        c = colours[p.kind]
        t = times[p.kind]
        label = f"{p.kind}: {'t_min' if p.kind == 'fastest' else 't_max'} = " + \
            (f"{t:.3g} s" if math.isfinite(t) else "inf")
        ax_b.plot(p.times, p.q, color=c, lw=2, label=label)
        t_right = max(t_right, float(p.times[-1]))
        if math.isfinite(t):
            ax_b.axvline(t, color=c, lw=0.8, ls=":")
        if ax_h is not None:
            ax_h.step(p.times, np.degrees(p.headings), where="post", color=c, lw=1.5, label=p.kind)
    cf = getattr(result, "closed_form", None)
    if closed_form and cf is not None:
        tt = np.linspace(0.0, t_right, 200)
        for kind, c in (("fast", colours["fastest"]), ("slow", colours["slowest"])):
            ax_b.plot(tt, cf.belief_at(tt, kind), color=c, lw=1, ls="--", alpha=0.7)
        ax_b.plot([], [], color="0.4", lw=1, ls="--", label="closed form")
    ax_b.axhline(result.target, color="k", lw=1, ls="--", label=f"target {result.target:g}")
    ax_b.set_xlim(0.0, t_right * 1.02 if t_right > 0 else 1.0)
    ax_b.set_ylim(0.0, 1.0)
    ax_b.set_xlabel("time (s)")
    ax_b.set_ylabel(f"P(λ* = {result.label})")
    ax_b.set_title(f"prior {result.prior[result.true_lambda]:g}, δ = {result.delta:g} 1/rad", fontsize=10)
    ax_b.legend(fontsize=8, loc="lower right")
    if ax_h is not None:
        if cf is not None:  # the allowed headings {u : P(u|λ*) >= δ} (the same at every position)
            for k, (a, b) in enumerate(cf.arcs):
                ax_h.axhspan(np.degrees(a), np.degrees(b), color="0.85", zorder=0,
                             label="allowed (P(u|λ*) >= δ)" if k == 0 else None)
        ax_h.set_xlabel("time (s)")
        ax_h.set_ylabel("heading (deg)")
        ax_h.set_title("observation sequences", fontsize=10)
        ax_h.legend(fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
