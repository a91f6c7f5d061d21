"""Figures of predictions (matplotlib): occupancies over time, the paper's comparison figures.

Every function returns the Figure (and saves it as PNG when `path` is given). matplotlib is imported
lazily with the Agg backend when no backend is set, so `import reach` stays light and headless.
"""
from __future__ import annotations

import numpy as np

COLORS = {"bafrs": "#c2185b", "bayes": "#00897b", "frs": "#9e9e9e", "walk": "#1a237e"}


def _plt():
    import matplotlib
    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg", force=False)
        except Exception:  # pragma: no cover - a backend already in use
            pass
    import matplotlib.pyplot as plt
    return plt


def draw_geometry(ax, geom, **kwargs):
    """Fill a shapely Polygon or MultiPolygon (holes drawn as holes) on a matplotlib axis."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    if geom is None or geom.is_empty:
        return
    polys = getattr(geom, "geoms", [geom])
    for i, poly in enumerate(polys):
        if poly.geom_type != "Polygon":
            continue
        if i > 0:
            kwargs = {k: v for k, v in kwargs.items() if k != "label"}
        rings = [np.asarray(poly.exterior.coords)] + [np.asarray(r.coords) for r in poly.interiors]
        verts = np.concatenate(rings)
        codes = np.concatenate([[Path.MOVETO] + [Path.LINETO] * (len(r) - 2) + [Path.CLOSEPOLY] for r in rings])
        ax.add_patch(PathPatch(Path(verts, codes), **kwargs))


def _finish(fig, path):
    if path is not None:
        fig.savefig(path, dpi=120, bbox_inches="tight")
    return fig


def plot_occupancy(occ, times=None, ax=None, color=COLORS["bafrs"], label=None, cmap=None, path=None):
    """Outline the sets of an Occupancy at `times` (default: every output time), later times darker."""
    plt = _plt()
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 5))
    times = occ.times if times is None else np.atleast_1d(times)
    n = len(times)
    for i, t in enumerate(times):
        a = 0.15 + 0.6 * (i + 1) / n
        draw_geometry(ax, occ.at(t), facecolor="none", edgecolor=color, alpha=a, lw=1.2,
                      label=label if i == n - 1 else None)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return _finish(fig or ax.figure, path)


def plot_comparison(occupancies: dict, t: float, goals=None, position=(0.0, 0.0), ax=None, title=None,
                    extent=None, path=None):
    """The paper's front figure: several predictors' sets at time t on one axis.

    occupancies: {"frs": occ, "bafrs": occ, "bayes": occ, ...} (keys pick the colours; any name works).
    Larger sets are drawn first so the smaller ones stay visible.
    """
    plt = _plt()
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 5))
    items = sorted(occupancies.items(), key=lambda kv: -kv[1].at(t).area)
    for name, occ in items:
        c = COLORS.get(name, None)
        draw_geometry(ax, occ.at(t), facecolor=c, edgecolor=c, alpha=0.45, lw=1.0, label=name)
    if goals is not None:
        g = np.asarray(goals, float)
        ax.plot(g[:, 0], g[:, 1], "k*", ms=12, label="goals")
    ax.plot(*position, "ko", ms=5)
    ax.set_aspect("equal")
    if extent is not None:
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(extent[2], extent[3])
    else:
        ax.autoscale_view()
    ax.set_title(title or f"t = {t:g} s")
    ax.legend(loc="upper left", fontsize=8)
    return _finish(fig or ax.figure, path)


def plot_prior_delta_grid(make_bafrs, make_bayes, frs_occ, priors=(0.5, 0.9), deltas=(0.05, 0.1, 0.2),
                          position=(0.0, 0.0), times=None, goals=None, extent=(-1.5, 2.5, -2.0, 2.0), path=None):
    """The paper's figure 2: BA-FRS (magenta), Bayesian 95 % set (teal) and full FRS (grey) at the final time,
    rows = priors P(g1), columns = δ. make_bafrs(delta) and make_bayes() build predictors."""
    plt = _plt()
    fig, axes = plt.subplots(len(priors), len(deltas), figsize=(3.2 * len(deltas), 3.2 * len(priors)),
                             squeeze=False, sharex=True, sharey=True)
    bayes = make_bayes()
    for i, prior in enumerate(priors):
        belief = (prior, 1.0 - prior)
        bocc = bayes.predict(position, belief, times)
        for j, d in enumerate(deltas):
            occ = make_bafrs(d).predict(position, belief, times)
            plot_comparison({"frs": frs_occ, "bafrs": occ, "bayes": bocc}, times[-1], goals=goals,
                            position=position, ax=axes[i, j], extent=extent,
                            title=f"P(g1) = {prior:g}, δ = {d:g}")
            if (i, j) != (0, 0):
                axes[i, j].get_legend().remove()
    fig.tight_layout()
    return _finish(fig, path)


def plot_bafrs_3d(solution, times=None, level=0.0, path=None, belief_axis=2, stride=2):
    """The paper's figure 3: the joint (x, y, P(g1)) set at a few times (3-D scatter of its boundary cells)
    and its (x, y) projections over time."""
    plt = _plt()
    grid = solution.grid
    times = solution.times if times is None else np.atleast_1d(times)
    fig = plt.figure(figsize=(10, 4.5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    cmap = plt.get_cmap("plasma")
    X, Y, B = np.meshgrid(*grid.axes[:3], indexing="ij")
    from .occupancy import Occupancy
    occ = Occupancy.from_values(grid, solution.times, solution.values, dims=(0, 1), margin=0.0)
    for i, t in enumerate(times):
        k = int(np.argmin(np.abs(solution.times - t)))
        V = solution.values[k]
        # boundary cells: inside, with an outside neighbour
        inside = V <= level
        edge = inside & ~(np.roll(inside, 1, 0) & np.roll(inside, -1, 0) & np.roll(inside, 1, 1)
                          & np.roll(inside, -1, 1) & np.roll(inside, 1, 2) & np.roll(inside, -1, 2))
        sel = edge[::stride, ::stride, ::stride]
        c = cmap(i / max(1, len(times) - 1))
        ax3.scatter(X[::stride, ::stride, ::stride][sel], Y[::stride, ::stride, ::stride][sel],
                    B[::stride, ::stride, ::stride][sel], s=2, color=c, alpha=0.5)
        draw_geometry(ax2, occ.at(solution.times[k]), facecolor="none", edgecolor=c, lw=1.5,
                      label=f"t = {solution.times[k]:.2g} s")
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("P(g1)")
    ax2.set_aspect("equal")
    ax2.autoscale_view()
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return _finish(fig, path)


def plot_distribution(grid, probs, ax=None, path=None, title=None):
    """A position distribution (the Bayesian predictor's, shape (nx, ny)) as an image."""
    plt = _plt()
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(5, 4))
    x, y = grid.axes[0], grid.axes[1]
    im = ax.pcolormesh(x, y, np.asarray(probs).T, shading="nearest", cmap="viridis")
    (fig or ax.figure).colorbar(im, ax=ax, label="probability per cell")
    ax.set_aspect("equal")
    ax.set_title(title or "position distribution")
    return _finish(fig or ax.figure, path)
