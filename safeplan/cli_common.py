"""What the `safeplan` sub-commands share: messages on stderr, metrics made JSON-ready, an episode's figures."""
from __future__ import annotations

import math
import sys

from .output_files import OutputDir


def _say(msg: str, quiet: bool = False):
    if not quiet:
        print(msg, file=sys.stderr)


def _jsonable_metrics(m: dict) -> dict:
    def fix(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        return v
    return fix(m)


def _figures(episode, out: OutputDir, animate: bool, names: dict) -> list:
    import matplotlib
    matplotlib.use("Agg", force=False)
    from . import plots
    written = []
    written.append(plots.save_figure(plots.plot_episode(episode).figure, out.file(names["trajectory"])))
    if any(h.occupancy is not None for s in episode.steps for h in s.humans):
        written.append(plots.save_figure(plots.plot_predictions(episode), out.file(names["predictions"])))
    if animate:
        p = out.file(names["animation"])
        plots.animate_episode(episode, p)
        written.append(p)
    return written
