"""Tables of the recorded closed-loop benchmark (benchmarks/recorded_closed_loop.py) that set two runs of the same
episodes side by side: the same sweep run by the code before and now, and the same windows and configurations run
as recorded and with a lead-in."""
from __future__ import annotations

import numpy as np
from _recorded_episodes import UNSEEN
from _recorded_rows import key_of, order_key, window_base

from safeplan.summary.stats import MOVING


def _counts(g) -> tuple:
    n = g["episodes"]
    return (n,) + tuple(round(g[m]["mean"] * n) for m in ("success", "collision", "collision_moving"))


def before_after_table(groups, before_groups) -> str:
    """Per group run both ways: episodes, successes, collisions and collisions while moving as *before / now*,
    and a line summing them; '' when no group of `groups` is in `before_groups`."""
    before = {key_of(dict(g, horizon=float(g["horizon"]))): _counts(g) for g in before_groups}
    lines = [("| predictor | calibration | horizon (s) | planner | lead-in (s) | n | success (before / now) | "
              "collisions | collisions while moving |"), "|---|---|---|---|---|---|---|---|---|"]
    both = []
    for g in groups:
        key = key_of(g)
        if key not in before:
            continue
        was, now = before[key], _counts(g)
        both.append((was, now))
        lines.append("| " + " | ".join(key) + f" | {now[0]} | " + " | ".join(f"{was[j]} / {now[j]}"
                                                                                for j in (1, 2, 3)) + " |")
    if not both:
        return ""
    tot = [sum(p[s][j] for p in both) for s in (0, 1) for j in range(4)]
    lines.append(f"| **all** | | | | | {tot[4]} | " + " | ".join(f"{tot[j]} / {tot[4 + j]}" for j in (1, 2, 3)) + " |")
    return "\n".join(lines)


def lead_in_table(rows, unseen_ids) -> str:
    """Per configuration run on the same windows with and without a lead-in: episodes, successes, collisions,
    collisions with a person in view for less than UNSEEN s (`unseen_ids`: their episode ids) and collisions
    while moving, as *without / with*; '' when no configuration ran both ways."""
    def config(r):
        return key_of(r)[:4]
    runs: dict = {}
    for r in rows:
        if r.get("status") == "ok":
            runs.setdefault((config(r), window_base(str(r["scenario"]))), {})[float(r["lead_in"])] = r
    pairs: dict = {}
    for (cfg, _), by_lead in runs.items():
        if 0.0 in by_lead:
            for lead, r in by_lead.items():
                if lead > 0:
                    pairs.setdefault(cfg + (f"{lead:g}",), []).append((by_lead[0.0], r))
    if not pairs:
        return ""

    def counts(rs):
        return (sum(bool(r.get("success")) for r in rs), sum(bool(r.get("collision")) for r in rs),
                sum(r["episode_id"] in unseen_ids for r in rs),
                sum(bool(r.get("collision")) and (r.get("contact_speed") or 0.0) > MOVING for r in rs))
    lines = [("| predictor | calibration | horizon (s) | planner | lead-in (s) | windows | success (without / with) | "
              f"collisions | collisions, person in view < {UNSEEN:g} s | collisions while moving |"),
             "|---|---|---|---|---|---|---|---|---|---|"]
    total = np.zeros(9, dtype=int)
    for key in sorted(pairs, key=order_key):
        was, now = counts([a for a, _ in pairs[key]]), counts([b for _, b in pairs[key]])
        total += np.array((len(pairs[key]),) + was + now)
        lines.append("| " + " | ".join(key) + f" | {len(pairs[key])} | "
                     + " | ".join(f"{a} / {b}" for a, b in zip(was, now)) + " |")
    lines.append(f"| **all** | | | | | {total[0]} | " + " | ".join(f"{total[1 + j]} / {total[5 + j]}"
                                                                    for j in range(4)) + " |")
    return "\n".join(lines)
