"""Figures of closed-loop episodes: the trajectory figure, predicted sets over time, comparisons, animations.

Every function takes an `Episode` (or several) and returns matplotlib objects; nothing is shown or saved unless
asked (`save_figure`, `animate_episode(path=...)`). Use a non-interactive backend (MPLBACKEND=Agg) on servers.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.path import Path as MplPath
from shapely.geometry import MultiPolygon, Polygon

ROBOT_COLOR = "tab:blue"
HUMAN_COLORS = ("tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
SET_COLORS = {"bafrs": "magenta", "bayes": "teal", "frs": "grey"}


def _pyplot():
    import matplotlib.pyplot as plt
    return plt


def geometry_patch(geom, **kwargs):
    """A matplotlib PathPatch of a shapely Polygon / MultiPolygon (holes kept), or None if empty."""
    from matplotlib.patches import PathPatch
    if geom is None or geom.is_empty:
        return None
    polys = [geom] if isinstance(geom, Polygon) else [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)]
    if isinstance(geom, MultiPolygon):
        polys = list(geom.geoms)
    verts, codes = [], []
    for p in polys:
        for ring in [p.exterior, *p.interiors]:
            xy = np.asarray(ring.coords)
            if len(xy) < 3:
                continue
            verts.append(xy)
            codes.append(np.array([MplPath.MOVETO] + [MplPath.LINETO] * (len(xy) - 2) + [MplPath.CLOSEPOLY]))
    if not verts:
        return None
    return PathPatch(MplPath(np.concatenate(verts), np.concatenate(codes)), **kwargs)


def _add_geom(ax, geom, **kwargs):
    patch = geometry_patch(geom, **kwargs)
    if patch is not None:
        ax.add_patch(patch)
    return patch


def _disk(ax, xy, r, **kwargs):
    from matplotlib.patches import Circle
    c = Circle(tuple(xy), r, **kwargs)
    ax.add_patch(c)
    return c


def plot_world(ax, scenario, legend: bool = True):
    """Bounds, static obstacles, the robot's goal (with its tolerance) and each person's modelled goals.

    `scenario`: a `safeplan.scenario.Scenario` (or its dict in the file layout, read with `scenario_from_dict`).
    """
    if isinstance(scenario, dict):
        from .scenario import scenario_from_dict
        scenario = scenario_from_dict(scenario, source="<plot_world>")
    w = scenario.world
    xmin, ymin, xmax, ymax = w.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin], color="k",
            lw=2.0 if w.enclosed else 0.5)
    for o in w.obstacles:
        _add_geom(ax, o.geometry, facecolor="0.3", edgecolor="k", lw=0.8)
    r = scenario.robot
    ax.plot(*r.goal, marker="*", ms=14, color=ROBOT_COLOR, mec="k", ls="none", label="robot goal" if legend else None)
    _disk(ax, r.goal, r.goal_tolerance, fill=False, ls="--", color=ROBOT_COLOR, lw=0.8)
    first = True
    for h in scenario.humans:
        m = h.model
        if m.kind == "goal_directed":
            g = np.asarray(m.goals)
            ax.plot(g[:, 0], g[:, 1], "x", color="red", ms=9, mew=2,
                    label="modelled human goals" if legend and first else None)
            first = False
        b = h.behaviour
        if b.kind == "goal":
            ax.plot(*b.goal, marker="o", mfc="none", color="red", ms=9, ls="none",
                    label="true human goal" if legend else None)


def _step_index(episode, t):
    ts = np.array([s.t for s in episode.steps])
    return int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1)) if len(ts) else None


def plot_episode(episode, ax=None, predictions: str = "some", every: float = 1.0, legend: bool = True,
                 title: str | None = None):
    """The trajectory figure: world, robot path, people's true paths over the episode, collisions (red) and
    predicted sets.

    Parameters
    ----------
    episode : Episode
        The episode to draw.
    ax : matplotlib.axes.Axes, optional
        Draw on these axes; default a new figure.
    predictions : {"some", "all", "none"}
        Predicted sets to draw: the horizon's last set at a few steps, at every step, or none.
    every : float
        Period of the robot and people disks, s (labelled with the time every 2 s).
    legend : bool
        Draw a legend.
    title : str, optional
        Axes title; default the scenario, predictor, seed and outcome.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on (x and y in m).
    """
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 5.5))
    sc = episode.scenario
    plot_world(ax, sc, legend=legend)
    color = SET_COLORS.get(episode.predictor, "magenta")
    if predictions != "none" and episode.steps:
        idx = range(len(episode.steps))
        if predictions == "some":
            idx = np.unique(np.linspace(0, len(episode.steps) - 1, min(5, len(episode.steps))).astype(int))
        labelled = False
        for k in idx:
            for hs in episode.steps[k].humans:
                if hs.occupancy is not None:
                    ahead = float(hs.occupancy.times[-1] - hs.occupancy.times[0])
                    _add_geom(ax, hs.occupancy.sets[-1], facecolor=color, alpha=0.12, edgecolor=color, lw=0.6,
                              label=None if labelled else f"{episode.predictor} set at +{ahead:g} s")
                    labelled = True
    t_end = float(episode.times[-1])
    R = float(sc.robot.radius)
    tt = np.linspace(0, t_end, max(2, int(t_end / 0.05)))
    rp = episode.robot_position(tt)
    ax.plot(rp[:, 0], rp[:, 1], color=ROBOT_COLOR, lw=2, label="robot" if legend else None)
    marks = np.arange(0.0, t_end + 1e-9, every)
    for t in marks:
        p = episode.robot_position(t)
        _disk(ax, p, R, fill=False, color=ROBOT_COLOR, lw=0.8, alpha=0.6)
    for i, name in enumerate(episode.human_names):
        c = HUMAN_COLORS[i % len(HUMAN_COLORS)]
        act = np.array([episode.human_present(i, t) for t in tt])
        hp = episode.human_position(i, tt)
        hp = np.where(act[:, None], hp, np.nan)
        ax.plot(hp[:, 0], hp[:, 1], color=c, lw=1.6, label=name if legend else None)
        rho = float(episode.human_radii[i])
        for t in marks:
            if episode.human_present(i, t):
                _disk(ax, episode.human_position(i, t), rho, fill=False, color=c, lw=0.8, alpha=0.6)
        for t in marks[::max(1, int(round(2.0 / every)))]:
            if episode.human_present(i, t):
                p, q = episode.robot_position(t), episode.human_position(i, t)
                ax.annotate(f"{t:g}", q, fontsize=7, color=c, xytext=(3, 3), textcoords="offset points")
                ax.annotate(f"{t:g}", p, fontsize=7, color=ROBOT_COLOR, xytext=(3, 3), textcoords="offset points")
    for col in episode.outcome.get("collisions", []):
        p = episode.robot_position(col["time"])
        ax.plot(*p, marker="X", ms=14, color="red", mec="k", ls="none", label="collision" if legend else None)
    if title is None:
        m = episode.metrics()
        tg = m["time_to_goal"]
        title = (f"{episode.name}: {episode.label}, seed {episode.seed}\n"
                 f"{'collision' if m['collision'] else 'no collision'}, "
                 f"{'goal at %.1f s' % tg if tg is not None else 'goal not reached'}, "
                 f"min distance {m['min_distance'] or float('nan'):.2f} m")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.8, borderaxespad=0.0)
    return ax


def plot_predictions(episode, human: int = 0, steps=None, ncols: int = 3):
    """Predicted sets over time: one panel per chosen step, each with the sets over the horizon coloured by
    their time, the person's true future positions at the same times (dots), and the robot with its plan.

    Parameters
    ----------
    episode : Episode
        The episode to draw.
    human : int
        Index of the person.
    steps : sequence of int, optional
        Indices of the planning steps to draw; default up to 6 evenly spaced steps with a prediction.
    ncols : int
        Panels per row.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    plt = _pyplot()
    from matplotlib import cm
    chosen = [k for k, s in enumerate(episode.steps) if s.humans and s.humans[human].occupancy is not None]
    if steps is None:
        steps = [chosen[j] for j in np.unique(np.linspace(0, len(chosen) - 1, min(6, len(chosen))).astype(int))] \
            if chosen else []
    n = max(1, len(steps))
    ncols = min(ncols, n)
    nrows = int(math.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.6 * nrows), squeeze=False)
    sc = episode.scenario
    R = float(sc.robot.radius)
    for ax, k in zip(axes.flat, steps):
        s = episode.steps[k]
        plot_world(ax, sc, legend=False)
        occ = s.humans[human].occupancy
        cmap = cm.viridis
        T = len(occ.times)
        for j in range(T - 1, -1, -1):
            c = cmap(j / max(T - 1, 1))
            _add_geom(ax, occ.sets[j], facecolor=c, alpha=0.25, edgecolor=c, lw=0.8)
        present = [episode.human_present(human, t) for t in occ.times]
        fut = episode.human_position(human, occ.times)
        ax.scatter(fut[present, 0], fut[present, 1], c=np.arange(T)[present], cmap=cmap, s=14, edgecolors="k",
                   linewidths=0.5, zorder=5)
        plan = np.asarray(s.plan.get("states", []))
        if len(plan):
            ax.plot(plan[:, 0], plan[:, 1], color=ROBOT_COLOR, lw=1.2, ls="--")
        _disk(ax, s.robot_state[:2], R, color=ROBOT_COLOR, alpha=0.7)
        b = s.humans[human].belief
        btxt = "(" + ", ".join(f"{v:.2f}" for v in b) + ")" if b else "-"
        ax.set_title(f"t = {s.t:.1f} s, belief {btxt}\nplan: {s.plan.get('status', '')}", fontsize=8)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(f"{episode.name}: {episode.label} predictions of {episode.human_names[human]} "
                 f"(colour: time ahead, 0 to {_look_ahead(episode, human):g} s; dots: where the person really was)",
                 fontsize=9)
    fig.tight_layout()
    return fig


def _look_ahead(episode, human: int) -> float:
    for s in episode.steps:
        occ = s.humans[human].occupancy if s.humans else None
        if occ is not None:
            return float(occ.times[-1] - occ.times[0])
    return 0.0


def plot_comparison(episodes, labels=None, predictions: str = "some"):
    """Trajectory figures of several episodes side by side (same scenario).

    Parameters
    ----------
    episodes : sequence of Episode
        The episodes, one panel each.
    labels : sequence of str, optional
        A first title line per panel (replacing the episode name and label); default the titles of
        `plot_episode`.
    predictions : {"some", "all", "none"}
        Predicted sets to draw, as for `plot_episode`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    plt = _pyplot()
    n = len(episodes)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.6), squeeze=False)
    for j, (ax, ep) in enumerate(zip(axes[0], episodes)):
        plot_episode(ep, ax=ax, predictions=predictions, legend=(j == n - 1))
        if labels is not None:
            ax.set_title(labels[j] + "\n" + ax.get_title().split("\n", 1)[-1], fontsize=9)
    fig.tight_layout()
    return fig


def save_figure(fig, path) -> Path:
    p = Path(path)
    fig.savefig(p, dpi=120, bbox_inches="tight")
    _pyplot().close(fig)
    return p


def animate_episode(episode, path=None, fps: int = 10, speedup: float = 2.0, human_trail: float = 3.0,
                    dpi: int = 80):
    """An animation of the episode: robot and people (disks, trails), the current plan, and the current step's
    predicted set at the frame's time (and fainter, the sets over the rest of the horizon).

    Parameters
    ----------
    episode : Episode
        The episode to animate.
    path : str or os.PathLike, optional
        Write the animation there: a GIF (matplotlib's PillowWriter) or, for `.mp4`, with ffmpeg when
        available.
    fps : int
        Frames per second of the output.
    speedup : float
        Simulated seconds per second of animation: frames are `speedup` / `fps` simulated seconds apart.
    human_trail : float
        Length of the people's trails, s.
    dpi : int
        Resolution of the written file.

    Returns
    -------
    matplotlib.animation.FuncAnimation
        The animation.
    """
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle
    sc = episode.scenario
    R = float(sc.robot.radius)
    t_end = float(episode.times[-1])
    frames = np.arange(0.0, t_end + 1e-9, speedup / fps)
    fig, ax = plt.subplots(figsize=(6.0, 4.8))
    plot_world(ax, sc, legend=False)
    color = SET_COLORS.get(episode.predictor, "magenta")
    tt = np.linspace(0, t_end, max(2, int(t_end / 0.05)))
    rp_all = episode.robot_position(tt)
    (trail,) = ax.plot([], [], color=ROBOT_COLOR, lw=1.5)
    (plan_line,) = ax.plot([], [], color=ROBOT_COLOR, ls="--", lw=1)
    robot = Circle((0, 0), R, color=ROBOT_COLOR, alpha=0.8, zorder=4)
    ax.add_patch(robot)
    people = []
    for i in range(len(episode.human_names)):
        c = HUMAN_COLORS[i % len(HUMAN_COLORS)]
        (line,) = ax.plot([], [], color=c, lw=1.2)
        disk = Circle((0, 0), float(episode.human_radii[i]), color=c, alpha=0.8, zorder=4)
        ax.add_patch(disk)
        people.append((line, disk))
    title = ax.set_title("", fontsize=9)
    dynamic = []

    def draw(t):
        for p in dynamic:
            p.remove()
        dynamic.clear()
        k = _step_index(episode, t)
        if k is not None:
            s = episode.steps[k]
            for hs in s.humans:
                occ = hs.occupancy
                if occ is None:
                    continue
                later = [g for tj, g in zip(occ.times, occ.sets) if tj >= t]
                if later:
                    p = _add_geom(ax, later[-1], facecolor=color, alpha=0.08, edgecolor="none")
                    if p is not None:
                        dynamic.append(p)
                if occ.covers(t):
                    p = _add_geom(ax, occ.at(t), facecolor=color, alpha=0.35, edgecolor=color, lw=0.8)
                    if p is not None:
                        dynamic.append(p)
            plan = np.asarray(s.plan.get("states", []))
            plan_line.set_data(plan[:, 0], plan[:, 1]) if len(plan) else plan_line.set_data([], [])
        upto = rp_all[: max(1, int(t / 0.05) + 1)]
        trail.set_data(upto[:, 0], upto[:, 1])
        robot.center = tuple(episode.robot_position(t))
        for i, (line, disk) in enumerate(people):
            present = episode.human_present(i, t)
            disk.set_visible(present)
            line.set_visible(present)
            if present:
                tr = np.linspace(max(0.0, t - human_trail), t, 20)
                hp = episode.human_position(i, tr)
                line.set_data(hp[:, 0], hp[:, 1])
                disk.center = tuple(hp[-1])
        title.set_text(f"{episode.name}: {episode.label}   t = {t:4.1f} s")
        return []

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    if path is not None:
        p = Path(path)
        if p.suffix == ".mp4":
            from matplotlib.animation import FFMpegWriter, writers
            if not writers.is_available("ffmpeg"):
                raise RuntimeError("writing MP4 needs ffmpeg on the PATH; write a .gif instead")
            anim.save(p, writer=FFMpegWriter(fps=fps), dpi=dpi)
        else:
            anim.save(p, writer=PillowWriter(fps=fps), dpi=dpi)
        plt.close(fig)
    return anim
