"""The figures of a sweep summary (matplotlib, Agg): rates per scenario, metrics against delta and the prior, the
recorded-pedestrian coverage."""
from __future__ import annotations

from pathlib import Path

from .stats import PLOT_METRICS, RATES, coverage_by_lookahead, summarize
from .tables import _is_recorded, _sort_key, at_base

def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


_COLOURS = {"bafrs": "tab:blue", "bayes": "tab:red", "frs": "tab:gray"}
_STYLES = {"nlp": "-", "spline": "--"}


def plot_against(rows, x: str, scenario: str, path, metrics=PLOT_METRICS) -> Path | None:
    """One figure of `metrics` against the axis column `x` (δ or prior) for one scenario: a line with 95 % error
    bars per predictor + planner that varies with x, a horizontal line with a shaded 95 % band for those that
    do not (e.g. the Bayesian and FRS predictors against δ). None if x takes fewer than two values there."""
    mine = [r for r in rows if r["scenario"] == scenario and r.get("status") == "ok"]
    xs = sorted({r.get(x) for r in mine if isinstance(r.get(x), (int, float)) and not isinstance(r.get(x), bool)})
    if len(xs) < 2:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.3 * len(metrics), 3.0), squeeze=False)
    combos = sorted({(r["predictor"], r["planner"]) for r in mine}, key=lambda c: (_sort_key(c[0]), _sort_key(c[1])))
    dodge = 0.012 * (xs[-1] - xs[0])      # spread the error bars of the combinations a little along x
    for ax, (m, title) in zip(axes[0], metrics):
        for k, (pred, plan) in enumerate(combos):
            sub = [r for r in mine if r["predictor"] == pred and r["planner"] == plan]
            colour, style = _COLOURS.get(pred, None), _STYLES.get(plan, ":")
            label = f"{pred} + {plan}"
            varying = [r for r in sub if r.get(x) in xs]
            if len({r.get(x) for r in varying}) >= 2:
                groups = sorted(summarize(varying, [x], (m,)), key=lambda g: g[x])
                gx = [g[x] + (k - (len(combos) - 1) / 2) * dodge for g in groups if g[m]["mean"] is not None]
                gy = [g[m]["mean"] for g in groups if g[m]["mean"] is not None]
                lo = [max(0.0, g[m]["mean"] - (g[m]["lo"] if g[m]["lo"] is not None else g[m]["mean"]))
                      for g in groups if g[m]["mean"] is not None]
                hi = [max(0.0, (g[m]["hi"] if g[m]["hi"] is not None else g[m]["mean"]) - g[m]["mean"])
                      for g in groups if g[m]["mean"] is not None]
                ax.errorbar(gx, gy, yerr=[lo, hi], color=colour, linestyle=style, marker="o", ms=3, capsize=2,
                            label=label)
            else:
                g = summarize(sub, [], (m,))[0][m]
                if g["mean"] is None:
                    continue
                ax.axhline(g["mean"], color=colour, linestyle=style, lw=1, label=label)
                if g["lo"] is not None and m not in RATES:
                    ax.axhspan(g["lo"], g["hi"], color=colour, alpha=0.08)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel({"delta": "δ (1/rad)", "prior": "prior P(λ₁)"}.get(x, x), fontsize=8)
        ax.tick_params(labelsize=7)
        if m in RATES:
            ax.set_ylim(-0.05, 1.05)
    axes[0][0].legend(fontsize=6, loc="best")
    fig.suptitle(f"{scenario}: against {x} (mean and 95 % CI over seeds)", fontsize=10)
    fig.tight_layout()
    return _write(plt, fig, path)


def plot_rates(rows, path, scenarios=None, axes=()) -> Path | None:
    """Success and collision rates (95 % Wilson bars) per predictor + planner, one panel per scenario, at the
    scenarios' base settings (`at_base` over the axis columns `axes`)."""
    ok = at_base([r for r in rows if r.get("status") == "ok" and not _is_recorded(r["scenario"])], axes)
    scenarios = scenarios or list(dict.fromkeys(r["scenario"] for r in ok))
    if not scenarios:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(scenarios), figsize=(3.2 * len(scenarios), 3.0), squeeze=False)
    for ax, s in zip(axes[0], scenarios):
        mine = [r for r in ok if r["scenario"] == s]
        groups = sorted(summarize(mine, ["predictor", "planner"], ("success", "collision")),
                        key=lambda g: (_sort_key(g["predictor"]), _sort_key(g["planner"])))
        for k, (m, colour) in enumerate((("success", "tab:green"), ("collision", "tab:red"))):
            xs = [i + (k - 0.5) * 0.38 for i in range(len(groups))]
            ys = [g[m]["mean"] or 0.0 for g in groups]
            err = [[max(0.0, y - (g[m]["lo"] if g[m]["lo"] is not None else y)) for y, g in zip(ys, groups)],
                   [max(0.0, (g[m]["hi"] if g[m]["hi"] is not None else y) - y) for y, g in zip(ys, groups)]]
            ax.bar(xs, ys, width=0.38, color=colour, yerr=err, capsize=2, label=m)
        ax.set_xticks(range(len(groups)), [f"{g['predictor']}\n{g['planner']}" for g in groups], fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_title(s, fontsize=9)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    return _write(plt, fig, path)


def plot_recorded(rows, path) -> Path | None:
    """Recorded people: coverage against look-ahead per predictor, and coverage vs conservativeness per scene."""
    rec = [r for r in rows if r.get("status") == "ok" and _is_recorded(r["scenario"])]
    if not rec:
        return None
    plt = _pyplot()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.4))
    for pred in sorted({r["predictor"] for r in rec}, key=_sort_key):
        look = coverage_by_lookahead([r for r in rec if r["predictor"] == pred])
        taus = list(look)
        a1.plot(taus, [look[t]["mean"] for t in taus], marker="o", ms=3, color=_COLOURS.get(pred), label=pred)
        a1.fill_between(taus, [look[t]["lo"] for t in taus], [look[t]["hi"] for t in taus],
                        color=_COLOURS.get(pred), alpha=0.15)
        for g in summarize([r for r in rec if r["predictor"] == pred], ["scenario"], ("coverage", "conservativeness")):
            if g["coverage"]["mean"] is not None and g["conservativeness"]["mean"] is not None:
                a2.scatter(g["conservativeness"]["mean"], g["coverage"]["mean"], s=12, color=_COLOURS.get(pred))
        a2.scatter([], [], color=_COLOURS.get(pred), label=pred)
    a1.set_xlabel("look-ahead (s)")
    a1.set_ylabel("share of true positions inside")
    a1.set_ylim(0, 1.02)
    a1.set_title("coverage of the recorded people", fontsize=9)
    a1.legend(fontsize=7)
    a2.set_xlabel("predicted area / full FRS area")
    a2.set_ylabel("coverage")
    a2.set_ylim(0, 1.02)
    a2.set_title("per window and predictor", fontsize=9)
    a2.legend(fontsize=7)
    fig.tight_layout()
    return _write(plt, fig, path)


def _write(plt, fig, path) -> Path:
    """Save `fig` as `path` (PNG, 120 dpi; the folder is created), close it and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
