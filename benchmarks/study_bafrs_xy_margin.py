"""Refinement study of the BA-FRS xy resolution: the lag of the raw set behind the xy-converged set, in cells.

For each configuration (model, prior, δ, mode, xy cell h) the raw (margin 0, no belief allowance, clipped to the
exact reach disk) (x, y) sets are solved on the xy cells h, h/2 and h/4 with the same belief grid. Per output time
e1 = how far the h/4 set sticks out of the h set, e2 = how far it sticks out of the h/2 set (m). With a lag
L(h) = C h^p: e1 / e2 = 2^p + 1, so `order` p = log2(e1 / e2 - 1) (at the worst time; nan when e1 / e2 <= 2: not
converging), and the converged lag of the h set is `lag_extrapolated_cells` = e1 4^p / (4^p - 1) / h (p taken at
least 1/2). `lag_quarter_cells`: e1 / h; `step_quarter_cells`: e2 / h; `lag_half_cells`: how far the h/2 set
sticks out of the h set, / h. For two hypotheses `joint_lag_cells`: how far the h/4 set on 81 belief cells with
the interval +-0.1 (converged in both) sticks out of the h set, / h. The need at each time: the larger of e1 and
that, plus e2 (the h/4 set's own last refinement step). `out_cell_margin_m`: how far the need exceeds the cell
margin (`reach.default_margin`: one cell in set mode, half in tube mode); `out_default_m`: how far the h/4 sets
stick out of the default occupancy (cell margin + the bound). `bound_T_m`, `least_T_m`: the belief allowances at
the last time. `needed_*_cells`: the least shared margin (cells) with which max(cell margin, shared + allowance)
covers the need (`_1.5`: 1.5 times the need) at every time; `shared_cells`: the candidate SHARED_CELLS (in both
modes); `spare_*_cells`: min over the times of (max(cell margin, candidate + allowance) - need) / h;
`factor_*`: the least factor by which a buffer (cell + bound; shared + bound; shared + least) exceeds the need
(>= 1: covered). CPU seconds per prediction. Worst over the output times after the first.

Models: the scenarios' two-goal model (goals (2, +-2), sigma pi/4, 0.6 m/s, r0 0.15 m, 3 s) at priors 0.5 / 0.7 /
0.9 and δ 0.05 / 0.2 / 0.3; the tightness case (goals (2.5, 1) and (2.5, -2), sigma pi/5, δ 0.15, prior 0.7,
1.2 s, here with r0 0.15 m); the recorded windows' observed-heading model (rational / irrational, sigma 0.3, 1 m/s, δ 0.1, r0 0.2 m,
1.5 s) at priors 0.5 / 0.9; three goals ((2, 2), (2, -2), (-2.5, 0), sigma pi/4, δ 0.1, 17 belief cells, 1 s);
γ = 1 / s, 41 belief cells (K = 2), interval +-0.2, set and tube modes, xy cells 0.1 and 0.2 m.

    python benchmarks/study_bafrs_xy_margin.py [--json] [--quick] [--write-docs] [--cells 0.1,0.2]
        [--modes set,tube]
    python benchmarks/study_bafrs_xy_margin.py --cost [--json] [--repeats 5]

With --cost: the CPU seconds per prediction (median of --repeats runs after one untimed run, in one process) with
``xy_margin="cell"`` and ``"shared"``, on the tightness case (the default grid) and the paper grid (two goals,
0.1 m, 41 belief cells, 1.5 s); run it with NUMBA_NUM_THREADS=1 for one core.
"""
from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs

import reach
from reach.belief_resolution import sticks_out
from reach.xy_margin import xy_margin

#: the least order used to extrapolate (a smaller measured order counts as 1/2: a larger extrapolated lag)
MIN_ORDER = 0.5
#: the reference converged in both xy and belief (K = 2): xy cell h/4, this many belief cells, this interval
JOINT_BELIEF_CELLS, JOINT_HALFWIDTH = 81, 0.1
#: the candidate shared xy margin (cells) of the columns shared_cells, spare_* and factor_shared_* (both modes;
#: reach.xy_margin.XY_SHARED_CELLS ships it for set mode, where it covers every measured lag)
SHARED_CELLS = 0.3
#: the cases also solved in tube mode
TUBE_CASES = ("two_goal p0.5 d0.2", "observed p0.5 d0.1", "tightness p0.7 d0.15")
#: the factor on the lag of the column needed_bound_1.5_cells
SAFETY_CHECK = 1.5


def cases(quick: bool):
    """(name, human, delta, r0 (m), belief (K,), belief_cells, times (s)) of the study (see the docstring)."""
    two = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    t3 = np.linspace(0.0, 3.0, 13)
    out = [("two_goal p0.5 d0.2", two, 0.2, 0.15, (0.5, 0.5), 41, t3)]
    if quick:
        return out
    out += [("two_goal p0.9 d0.2", two, 0.2, 0.15, (0.9, 0.1), 41, t3),
            ("two_goal p0.7 d0.05", two, 0.05, 0.15, (0.7, 0.3), 41, t3),
            ("two_goal p0.7 d0.3", two, 0.3, 0.15, (0.7, 0.3), 41, t3),
            ("tightness p0.7 d0.15", reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6,
                                                             sigma=np.pi / 5), 0.15, 0.15, (0.7, 0.3), 41,
             np.linspace(0.0, 1.2, 13))]
    obs = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=0.0)
    t15 = np.linspace(0.0, 1.5, 7)
    out += [("observed p0.5 d0.1", obs, 0.1, 0.2, (0.5, 0.5), 41, t15),
            ("observed p0.9 d0.1", obs, 0.1, 0.2, (0.9, 0.1), 41, t15)]
    three = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0), (-2.5, 0.0)], speed=0.6, sigma=np.pi / 4)
    out += [("three_goal p(0.6,0.3,0.1) d0.1", three, 0.1, 0.15, (0.6, 0.3, 0.1), 17, np.linspace(0.0, 1.0, 5))]
    return out


def predictor(human, delta, r0, cell, belief_cells, mode, **kw):
    """A BA-FRS predictor of the study (the default band and solver, `mode`; edge reached: marked)."""
    settings = reach.Settings(scheme="weno5", integrator="rk2", mode=mode, dissipation="local", box_margin=8,
                              **reach.bafrs.default_band_settings(human.n_lambda - 1))
    return reach.BAFRSPredictor(human, delta=delta, cell=cell, belief_cells=belief_cells, r0=r0, settings=settings,
                                on_edge="mark", **kw)


def raw_sets(human, delta, r0, cell, belief_cells, mode, belief, times, halfwidth=0.2):
    """(raw sets clipped to the reach disk, grid, CPU s) at xy cell `cell`: margin 0, no belief allowance."""
    pred = predictor(human, delta, r0, cell, belief_cells, mode, margin=0.0, belief_margin=0.0,
                     belief_halfwidth=halfwidth)
    c0 = time.process_time()
    pred.predict((0.0, 0.0), belief, times)
    cpu = time.process_time() - c0
    sol = pred.last_solution
    raw = reach.Occupancy.from_values(sol.grid, times, sol.values, dims=(0, 1), margin=0.0)
    return reach.clip_to_reach(raw, (0.0, 0.0), r0, float(human.speed)).sets, sol.grid, cpu


def worst(ref, sets) -> np.ndarray:
    """How far (m) each reference set sticks out of the set at the same time, per time after the first."""
    return np.array([sticks_out(r, s) for r, s in zip(ref[1:], sets[1:])])


def needed_shared(need, allowance, cell_margin, h) -> float:
    """The least shared xy margin (cells of h) with which max(cell_margin, margin + allowance) >= need at every
    time (0 when the cell margin covers every time)."""
    over = need > cell_margin
    return float(max(((need - allowance)[over]).max() / h, 0.0)) if over.any() else 0.0


def covered(buffer, need) -> float:
    """The least factor by which a buffer (m, per time) exceeds the lag it must cover (m, per time)."""
    over = need > 0
    return float((buffer[over] / need[over]).min()) if over.any() else float("inf")


def study(args):
    rows = []
    cells = [float(c) for c in args.cells.split(",")]
    for name, human, delta, r0, belief, nb, times in cases(args.quick):
        for mode in args.modes.split(","):
            if mode == "tube" and name not in TUBE_CASES:
                continue
            for h in cells:
                fine = {f: raw_sets(human, delta, r0, h / f, nb, mode, belief, times) for f in (1, 2, 4)}
                coarse, grid, _ = fine[1]
                e1, e2 = worst(fine[4][0], coarse), worst(fine[4][0], fine[2][0])
                half = worst(fine[2][0], coarse)
                k = int(np.argmax(e1))
                ratio = e1[k] / e2[k] if e2[k] > 0 else float("inf")
                order = math.log2(ratio - 1.0) if 2.0 < ratio < float("inf") else float("nan")
                p = max(order, MIN_ORDER) if np.isfinite(order) else MIN_ORDER
                lag = e1.max() * 4.0 ** p / (4.0 ** p - 1.0)
                joint = np.zeros_like(e1)
                if human.n_lambda == 2:   # converged in both: h/4 and JOINT_BELIEF_CELLS with the thin interval
                    jsets = raw_sets(human, delta, r0, h / 4, JOINT_BELIEF_CELLS, mode, belief, times,
                                     halfwidth=JOINT_HALFWIDTH)[0]
                    joint = worst(jsets, coarse)
                need = np.maximum(e1, joint) + e2      # + the h/4 set's own last refinement step
                allowance, cpu = {}, {}
                for est in ("bound", "least"):
                    pred = predictor(human, delta, r0, h, nb, mode, belief_estimate=est, xy_margin="cell")
                    c0 = time.process_time()
                    occ = pred.predict((0.0, 0.0), belief, times)
                    cpu[est] = time.process_time() - c0
                    allowance[est] = pred.last_belief_margins[1:]
                    if est == "bound":
                        out_default = max(worst(fine[4][0], occ.sets).max(),
                                          worst(jsets, occ.sets).max() if human.n_lambda == 2 else 0.0)
                cm = xy_margin(grid, mode, "cell")
                f = SHARED_CELLS * h   # the candidate, in both modes
                rows.append({"case": name, "mode": mode, "cell_m": h, "lag_half_cells": float(half.max() / h),
                             "lag_quarter_cells": float(e1.max() / h), "step_quarter_cells": float(e2.max() / h),
                             "order": order, "lag_extrapolated_cells": float(lag / h),
                             "joint_lag_cells": float(joint.max() / h),
                             "out_cell_margin_m": float(max(need.max() - cm, 0.0)),
                             "out_default_m": float(out_default),
                             "bound_T_m": float(allowance["bound"][-1]), "least_T_m": float(allowance["least"][-1]),
                             "needed_bound_cells": needed_shared(need, allowance["bound"], cm, h),
                             "needed_bound_1.5_cells": needed_shared(SAFETY_CHECK * need, allowance["bound"], cm, h),
                             "needed_least_cells": needed_shared(need, allowance["least"], cm, h),
                             "needed_least_1.5_cells": needed_shared(SAFETY_CHECK * need, allowance["least"], cm, h),
                             "shared_cells": f / h,
                             "spare_bound_cells": float((np.maximum(cm, f + allowance["bound"]) - need).min() / h),
                             "spare_least_cells": float((np.maximum(cm, f + allowance["least"]) - need).min() / h),
                             "factor_cell_bound": covered(cm + allowance["bound"], need),
                             "factor_shared_bound": covered(np.maximum(cm, f + allowance["bound"]), need),
                             "factor_shared_least": covered(np.maximum(cm, f + allowance["least"]), need),
                             "bound_cpu_s": cpu["bound"], "least_cpu_s": cpu["least"],
                             "quarter_cpu_s": fine[4][2]})
                print(rows[-1], file=sys.stderr, flush=True)
    emit("BA-FRS xy resolution: lag of the raw set behind the xy-converged set (cells of the configuration)", rows,
         args.json, meta={"shared_cells": SHARED_CELLS, "min_order": MIN_ORDER,
                          "joint_reference": f"h/4, {JOINT_BELIEF_CELLS} belief cells +-{JOINT_HALFWIDTH}",
                          "safety_check": SAFETY_CHECK})
    return rows


def cost(args):
    """CPU seconds per prediction with the one-cell and the shared xy margin, in the same run."""
    tight = reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6, sigma=np.pi / 5)
    paper = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    runs = [("tightness case, default grid (0.1 m, 41 belief cells, 1.2 s)", tight, 0.15, (0.7, 0.3),
             np.linspace(0.0, 1.2, 13)),
            ("paper grid (two goals, 0.1 m, 41 belief cells, 1.5 s), prior 0.5, δ 0.2", paper, 0.2, (0.5, 0.5),
             np.linspace(0.0, 1.5, 16))]
    rows = []
    for label, human, delta, belief, times in runs:
        row = {"configuration": label}
        for kind in ("cell", "shared"):
            pred = reach.BAFRSPredictor(human, delta=delta, xy_margin=kind)
            pred.predict((0.0, 0.0), belief, times)          # compiles, untimed
            cpus = []
            for _ in range(args.repeats):
                c0 = time.process_time()
                occ = pred.predict((0.0, 0.0), belief, times)
                cpus.append(time.process_time() - c0)
            row[f"{kind}_cpu_s"] = float(np.median(cpus))
            row[f"{kind}_area_T_m2"] = float(occ.sets[-1].area)
        row["cpu_ratio"] = row["shared_cpu_s"] / row["cell_cpu_s"]
        rows.append(row)
        print(row, file=sys.stderr, flush=True)
    emit("BA-FRS xy margin: CPU seconds per prediction, shared vs one cell", rows, args.json,
         meta={"repeats": args.repeats, "numba_threads": os.environ.get("NUMBA_NUM_THREADS", "all")})


def main(argv=None):
    ap = parser(__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one case (two goals, prior 0.5), set mode, 0.2 m")
    ap.add_argument("--cost", action="store_true", help="the CPU cost of the two xy margins instead (see above)")
    ap.add_argument("--cells", default="0.1,0.2", help="xy cells, m, comma-separated")
    ap.add_argument("--modes", default="set,tube", help="set, tube")
    args = ap.parse_args(argv)
    if args.cost:
        cost(args)
    else:
        if args.quick:
            args.cells, args.modes = "0.2", "set"
        study(args)
    write_docs(args, "study_bafrs_xy_margin")


if __name__ == "__main__":
    main()
