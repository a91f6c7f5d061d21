"""Refinement study of the BA-FRS belief resolution: the shipped configurations against converged references.

For the configurations users get (belief cells 11, 15, 21, 31, 41 and 61 with the default interval +-0.2 and the
default margins: the one-cell xy margin and the belief-resolution allowance of reach.belief_resolution; the default of
reach.BAFRSPredictor for two hypotheses is 61 cells with "least", of safeplan and the cache the bound), at xy cells 0.1,
0.2 and 0.25 m, priors 0.5 / 0.9 / 0.98, set and tube modes, for the scenarios' two-goal model (goals (2, +-2),
sigma pi/4, 0.6 m/s, δ 0.2, r0 0.15 m, 3 s) and the recorded windows' observed-heading model (rational /
irrational, sigma 0.3, heading 0, 1 m/s, δ 0.1, r0 0.2 m, 1.5 s), each at γ = 1 / s: how far a reference sticks
out of the configuration's raw set (`raw_lag_m`), of its set with the xy margin alone (`out_xy_margin_m`), with
the worst-model bound (`out_bound_m`, `belief_estimate="bound"`), with the halved-resolution estimate
alone (`out_halved_m`) and with the smaller of the two (`out_least_m`, `belief_estimate="least"`; 0 = contained),
worst over the output times (every 0.25 s). The reference is the raw set (margin 0, clipped to the exact reach
disk) on the same xy cell with 161 belief cells and the thinner interval +-0.1; `ref_conv_m` is how far it sticks
out of the same on 81 cells (its own last refinement step). `lag_rate`: the largest over the times of (lag + the
reference's step) / (v (t - t0) db), the rate the bound must cover. `safety_needed`: the largest over the times
of (lag + the reference's step) / (the halved allowance / HALVED_SAFETY), the factor the halved estimate must
have (from 21 belief cells; below, every estimate is the bound). Allowances (`*_margin_T_m`) and areas at the
last time; `mc_inside` and `least_mc_inside`: the share of valid Monte-Carlo δ-likely path points
(reach.sample_delta_likely_paths) inside the default and the "least" occupancy. CPU seconds per prediction.

    python benchmarks/study_bafrs_resolution.py [--json] [--quick] [--write-docs]
        [--models two_goal,observed] [--cells 0.1,0.2,0.25] [--priors 0.5,0.9,0.98] [--modes set,tube]
        [--belief-cells 11,15,21,31,41,61] [--gamma 1.0] [--paths 200] [--intervals]
    python benchmarks/study_bafrs_resolution.py --tightness [--json] [--quick]
    python benchmarks/study_bafrs_resolution.py --cost [--json] [--repeats 5]

With --intervals: also the belief-interval study on the paper grid (two goals, xy cell 0.1 m, 1.5 s, the xy
margin alone) against a 161-cell reference with the interval +-0.1, behind the +-0.2 default.

With --tightness: the occupancy area of the predictor's configurations on the tightness case (goals (2.5, 1) and
(2.5, -2), sigma pi/5, speed 0.6 m/s, δ 0.15, prior (0.7, 0.3), 1.2 s) against converged raw references (margin
0, finest xy cell and belief resolution with the thinnest belief interval), with the references' own
convergence (area and symmetric difference to the next coarser one).

With --cost: the CPU seconds per prediction (median of --repeats runs after one untimed run, in one process) of
the worst-model bound and of "least" (a solve at half the belief resolution, and the smaller of the halved
estimate and the bound), with the halved estimate's own allowance, on the tightness case (the former default grid
of 41 belief cells and the default of 61), the scenarios' configuration (two-goal model, 0.2 m, 31 belief cells,
3 s) and the recorded windows' (observed-heading model, 0.25 m, 41 belief cells, 1.5 s); run it with
NUMBA_NUM_THREADS=1 for one core. The default against the former default: benchmarks/bench_bafrs_defaults.py.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np
import shapely

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser, write_docs

import reach
from reach.belief_resolution import HALVED_MIN_CELLS, HALVED_SAFETY

TIMES = np.linspace(0.0, 1.5, 16)


def sticks_out(ref, occ) -> float:
    geoms = getattr(ref, "geoms", [ref])
    pts = np.vstack([np.asarray(g.exterior.coords) for g in geoms])
    return float(shapely.distance(occ, shapely.points(pts)).max())


TIGHT_TIMES = np.linspace(0.0, 1.2, 13)


def tightness_human():
    return reach.GoalDirectedHuman(goals=[(2.5, 1.0), (2.5, -2.0)], speed=0.6, sigma=np.pi / 5)


def tightness_case(cell, belief_cells, halfwidth, band=8, clip=True, margin=None, pad=0.3, band_edges="extrapolate",
                   band_rebuild=None, **kw):
    """The tightness case's (occupancy, raw set at T, CPU seconds) for one configuration (`band`: one half-width
    in cells or one per axis; `kw`: further predictor options)."""
    widest = max(band) if isinstance(band, tuple) else band
    pred = reach.BAFRSPredictor(tightness_human(), delta=0.15, cell=cell, belief_cells=belief_cells,
                                belief_halfwidth=halfwidth, pad=pad, clip=clip, margin=margin, **kw,
                                settings=reach.Settings(scheme="weno5", integrator="rk2", box_margin=max(8, widest + 2),
                                                        band=band, band_edges=band_edges, band_rebuild=band_rebuild))
    c0 = time.process_time()
    occ = pred.predict((0.0, 0.0), (0.7, 0.3), TIGHT_TIMES)
    cpu = time.process_time() - c0
    sol = pred.last_solution
    raw = reach.Occupancy.from_values(sol.grid, TIGHT_TIMES, sol.values, margin=0.0)
    return occ, raw.sets[-1], cpu


def tightness(args):
    refs = [(0.05, 81, 0.1), (0.05, 161, 0.05)] if args.quick else [(0.05, 81, 0.1), (0.05, 161, 0.05),
                                                                    (0.025, 81, 0.1), (0.025, 161, 0.05)]
    rows = []
    prev = None
    for cell, nb, hw in refs:
        _, raw, cpu = tightness_case(cell, nb, hw, band=10, belief_margin=0.0)
        rows.append({"config": f"reference cell {cell} belief {nb} +-{hw}", "raw_area_T_m2": float(raw.area),
                     "occupancy_area_T_m2": float("nan"),
                     "sym_diff_to_previous_m2": float(raw.symmetric_difference(prev).area) if prev else float("nan"),
                     "cpu_s": cpu})
        prev = raw
        print(rows[-1], file=sys.stderr, flush=True)
    ref_area = float(prev.area)
    default = reach.bafrs.default_band_settings(1)
    default61 = reach.bafrs.default_band_settings(1, 61)     # the default's belief band on 61 cells: 15
    xy = {"belief_margin": 0.0}    # the xy margin alone
    configs = [("former default (box, no clip), xy margin alone",
                {"cell": 0.1, "belief_cells": 41, "halfwidth": 0.2, "clip": False, "band": None, **xy}),
               ("former default (band 6, clipped), xy margin alone",
                {"cell": 0.1, "belief_cells": 41, "halfwidth": 0.2, "band": 6, **xy}),
               (f"band {default['band']}, clipped, xy margin alone",
                dict(cell=0.1, belief_cells=41, halfwidth=0.2, **default, **xy)),
               ("interval +-0.1, xy margin alone", dict(cell=0.1, belief_cells=41, halfwidth=0.1, **default, **xy)),
               ("cell 0.05, xy margin alone", dict(cell=0.05, belief_cells=41, halfwidth=0.2, **default, **xy)),
               ("former default (41 cells): the bound", dict(cell=0.1, belief_cells=41, halfwidth=0.2, **default,
                                                             belief_estimate="bound")),
               ("41 cells, least: the smaller of the halved estimate and the bound",
                dict(cell=0.1, belief_cells=41, halfwidth=0.2, **default, belief_estimate="least")),
               ("61 cells, the bound", dict(cell=0.1, belief_cells=61, halfwidth=0.2, **default61,
                                            belief_estimate="bound")),
               ("default: 61 cells, least", dict(cell=0.1, belief_cells=61, halfwidth=0.2, **default61,
                                                 belief_estimate="least")),
               ("cell 0.05, least", dict(cell=0.05, belief_cells=41, halfwidth=0.2, **default, belief_estimate="least")),
               ("xy_margin shared, the bound", dict(cell=0.1, belief_cells=41, halfwidth=0.2, **default,
                                                    belief_estimate="bound", xy_margin="shared"))]
    for name, kw in configs:
        band = kw.pop("band")
        edges = kw.pop("band_edges", "extrapolate")
        rebuild = kw.pop("band_rebuild", None)
        extra = {k: kw[k] for k in ("belief_margin", "belief_estimate", "xy_margin") if k in kw}
        if band is None:
            pred = reach.BAFRSPredictor(tightness_human(), delta=0.15, belief_cells=kw["belief_cells"],
                                        belief_halfwidth=kw["halfwidth"], cell=kw["cell"], clip=kw["clip"], **extra,
                                        settings=reach.Settings(scheme="weno5", integrator="rk2", box_margin=8))
            c0 = time.process_time()
            occ = pred.predict((0.0, 0.0), (0.7, 0.3), TIGHT_TIMES)
            cpu = time.process_time() - c0
            sol = pred.last_solution
            raw = reach.Occupancy.from_values(sol.grid, TIGHT_TIMES, sol.values, margin=0.0).sets[-1]
        else:
            occ, raw, cpu = tightness_case(kw["cell"], kw["belief_cells"], kw["halfwidth"], band=band, pad=0.5,
                                           clip=kw.get("clip", True), band_edges=edges, band_rebuild=rebuild,
                                           **extra)
        rows.append({"config": name, "raw_area_T_m2": float(raw.area), "occupancy_area_T_m2": float(occ.sets[-1].area),
                     "sym_diff_to_previous_m2": float("nan"), "cpu_s": cpu,
                     "ratio_to_reference": float(occ.sets[-1].area) / ref_area})
        print(rows[-1], file=sys.stderr, flush=True)
    for r in rows:
        r.setdefault("ratio_to_reference", float("nan"))
    emit("BA-FRS tightness: occupancy area at T = 1.2 s vs converged raw references", rows, args.json,
         meta={"goals": "(2.5, 1), (2.5, -2)", "sigma": "pi/5", "delta": 0.15, "prior": 0.7, "horizon_s": 1.2,
               "reference_raw_area_m2": ref_area})


def cost(args):
    """CPU seconds per prediction of the "least" allowance against the bound, in the same run (see above)."""
    cases = [("tightness case, former default grid (0.1 m, 41 belief cells, 1.2 s)",
              lambda **kw: reach.BAFRSPredictor(tightness_human(), delta=0.15, belief_cells=41, **kw), (0.7, 0.3),
              TIGHT_TIMES),
             ("tightness case, default grid (0.1 m, 61 belief cells, 1.2 s)",
              lambda **kw: reach.BAFRSPredictor(tightness_human(), delta=0.15, **kw), (0.7, 0.3), TIGHT_TIMES)]
    for name, cell, nb, prior, label in (
            ("two_goal", 0.2, 31, 0.5, "scenarios, two-goal (0.2 m, 31 belief cells, 3 s), prior 0.5"),
            ("two_goal", 0.2, 31, 0.9, "scenarios, two-goal, prior 0.9"),
            ("observed", 0.25, 41, 0.5, "recorded windows, observed heading (0.25 m, 41 cells, 1.5 s), prior 0.5"),
            ("observed", 0.25, 41, 0.9, "recorded windows, observed heading, prior 0.9")):
        human, delta, gamma, r0, horizon = user_model(name)
        cases.append((label, lambda human=human, delta=delta, gamma=gamma, r0=r0, cell=cell, nb=nb, **kw:
                      user_predictor(human, delta, gamma, r0, cell, nb, 0.2, "set", **kw), (prior, 1.0 - prior),
                      np.linspace(0.0, horizon, round(horizon / 0.25) + 1)))
    rows = []
    for label, make, belief, times in cases:
        row = {"configuration": label}
        for estimate in ("bound", "least", "halved"):
            pred = make(belief_estimate=estimate)
            pred.predict((0.0, 0.0), belief, times)          # compiles, untimed
            cpus, estimate_cpus = [], []
            for _ in range(args.repeats if estimate != "halved" else 0):
                c0 = time.process_time()
                occ = pred.predict((0.0, 0.0), belief, times)
                cpus.append(time.process_time() - c0)
                estimate_cpus.append(pred.last_timing["cpu_belief_estimate"])
            if estimate == "halved":   # the estimate alone: its allowance (the same solves as "least")
                row["halved_allowance_T_m"] = float(pred.last_belief_margins[-1])
                continue
            row[f"{estimate}_cpu_s"] = float(np.median(cpus))
            row[f"{estimate}_allowance_T_m"] = float(pred.last_belief_margins[-1])
            row[f"{estimate}_area_T_m2"] = float(occ.sets[-1].area)
            if estimate == "least":
                row["halved_solve_cpu_s"] = float(np.median(estimate_cpus))
        row["cpu_ratio"] = row["least_cpu_s"] / row["bound_cpu_s"]
        rows.append(row)
        print(row, file=sys.stderr, flush=True)
    emit("BA-FRS belief allowance: CPU seconds per prediction, least vs the bound", rows, args.json,
         meta={"repeats": args.repeats, "numba_threads": os.environ.get("NUMBA_NUM_THREADS", "all")})


# --- the configurations users get: belief cells x xy cell x prior x mode x model, against converged references ---

USER_BELIEF_CELLS = (11, 15, 21, 31, 41, 61)
USER_CELLS = (0.1, 0.2, 0.25)
USER_PRIORS = (0.5, 0.9, 0.98)
USER_MODES = ("set", "tube")
#: reference: the same xy cell, a fine belief grid and a thin interval (a thinner interval only removes states, so
#: the reference contains the BA-FRS of the point belief once converged in the belief cells); its convergence is
#: checked against the next coarser belief grid with the same interval
REF_BELIEF_CELLS, REF_CHECK_CELLS, REF_HALFWIDTH = 161, 81, 0.1
#: the references' narrow band: that of 41 belief cells (10 cells along the belief axis)
REF_BAND_CELLS = 41


def user_model(name):
    """(human, delta, gamma, r0 (m), horizon (s)) of a model as the shipped configurations use it: the two-goal
    model of the scenarios (goals (2, +-2), sigma pi/4, 0.6 m/s, δ 0.2, 3 s) or the observed-heading model of the
    recorded windows (rational / irrational, sigma 0.3, heading 0, δ 0.1, 1.5 s; speed 1.0 m/s)."""
    if name == "two_goal":
        return reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4), 0.2, 1.0, 0.15, 3.0
    if name == "observed":
        return reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=0.0), 0.1, 1.0, 0.2, 1.5
    raise SystemExit(f"unknown model {name!r}; choose two_goal or observed")


def user_predictor(human, delta, gamma, r0, cell, belief_cells, halfwidth, mode, band_cells=None, **kw):
    """A predictor of the study; a set reaching the window's edge is marked, not refused (the window's edge lies
    beyond the exact reach disk, and every set compared is clipped to that disk): the column `edge_marked` counts
    the predictions of a row so marked. The narrow band is the predictor's default for `band_cells` belief cells
    (default `belief_cells`; the references keep the band of 41 cells, 10 along the belief axis)."""
    kw.setdefault("on_edge", "mark")
    band = reach.bafrs.default_band_settings(1, belief_cells if band_cells is None else band_cells)
    settings = reach.Settings(scheme="weno5", integrator="rk2", mode=mode, dissipation="local", box_margin=8, **band)
    return reach.BAFRSPredictor(human, delta=delta, gamma=gamma, cell=cell, belief_cells=belief_cells,
                                belief_halfwidth=halfwidth, r0=max(r0, 0.75 * cell), settings=settings, **kw)


def raw_sets(pred, position, times):
    """The raw zero level sets (margin 0) of the predictor's last solution, clipped to the exact reach disk."""
    sol = pred.last_solution
    raw = reach.Occupancy.from_values(sol.grid, times, sol.values, dims=(0, 1), margin=0.0)
    return reach.clip_to_reach(raw, position, pred.r0, float(pred.human.speed)).sets


def worst_sticks_out(ref_sets, sets) -> float:
    """The largest distance (m) of a reference point outside `sets`, over the times after the first."""
    return max(sticks_out(r, s) for r, s in zip(ref_sets[1:], sets[1:]) if not r.is_empty)


def lag_rate(ref_sets, check_sets, raw, times, speed, spacing) -> float:
    """The largest lag of the raw sets behind the converged set per (speed x elapsed time x belief spacing): at
    each time the lag behind the reference plus the reference's own last refinement step (how far it sticks out
    of the reference-check set), an estimate of how far the reference still is from convergence."""
    return max((sticks_out(r, s) + sticks_out(r, c)) / (speed * (t - times[0]) * spacing)
               for r, c, s, t in zip(ref_sets[1:], check_sets[1:], raw[1:], times[1:]) if not r.is_empty)


def needed_safety(ref_sets, check_sets, raw, estimate) -> float:
    """The smallest factor on the halved estimate that covers the lag: the largest over the times of (lag behind
    the reference + the reference's own last refinement step) / (the halved allowance / HALVED_SAFETY); 0 when
    there is no lag, inf when there is a lag and no estimate."""
    out = 0.0
    for r, c, s, e in zip(ref_sets[1:], check_sets[1:], raw[1:], estimate[1:]):
        if r.is_empty:
            continue
        need = sticks_out(r, s) + sticks_out(r, c)
        if need > 0:
            out = max(out, need / e if e > 0 else float("inf"))
    return out


def users(args):
    """The belief-resolution table over the configurations users get (see the module docstring)."""
    models = args.models.split(",")
    cells = [float(c) for c in args.cells.split(",")]
    priors = [float(p) for p in args.priors.split(",")]
    modes = args.modes.split(",")
    nbs = [int(n) for n in args.belief_cells.split(",")]
    rows = []
    rng = np.random.default_rng(0)
    position = np.zeros(2)
    for name in models:
        human, delta, gamma, r0, horizon = user_model(name)
        gamma = gamma if args.gamma is None else args.gamma
        times = np.linspace(0.0, horizon, round(horizon / 0.25) + 1)
        for prior in priors:
            belief = (prior, 1.0 - prior)
            paths = reach.sample_delta_likely_paths(human, position, belief, times, delta, gamma=gamma, n=args.paths,
                                                    rng=rng, initial_radius=0.0, return_info=True)
            pos, valid = paths[0], paths[2]["valid"]
            for mode in modes:
                for cell in cells:
                    refs = {}
                    for nb in (REF_CHECK_CELLS, REF_BELIEF_CELLS):
                        ref = user_predictor(human, delta, gamma, r0, cell, nb, REF_HALFWIDTH, mode, margin=0.0,
                                             belief_margin=0.0, band_cells=REF_BAND_CELLS)
                        c0 = time.process_time()
                        marked = ref.predict(position, belief, times).truncated_from is not None
                        refs[nb] = (raw_sets(ref, position, times), time.process_time() - c0, marked)
                    ref_sets, ref_cpu, _ = refs[REF_BELIEF_CELLS]
                    refs_marked = sum(r[2] for r in refs.values())
                    ref_conv = worst_sticks_out(ref_sets, refs[REF_CHECK_CELLS][0])
                    for nb in nbs:
                        bound = user_predictor(human, delta, gamma, r0, cell, nb, 0.2, mode, belief_estimate="bound")
                        c0 = time.process_time()
                        bound_occ = bound.predict(position, belief, times)
                        bound_cpu = time.process_time() - c0
                        halved = user_predictor(human, delta, gamma, r0, cell, nb, 0.2, mode, belief_estimate="halved")
                        halved_occ = halved.predict(position, belief, times)
                        pred = user_predictor(human, delta, gamma, r0, cell, nb, 0.2, mode, belief_estimate="least")
                        c0 = time.process_time()
                        occ = pred.predict(position, belief, times)
                        cpu = time.process_time() - c0
                        raw = raw_sets(pred, position, times)
                        xy_margin = reach.default_margin(pred.last_solution.grid, (0, 1), mode)
                        xy_only = reach.clip_to_reach(
                            reach.Occupancy.from_values(pred.last_solution.grid, times, pred.last_solution.values,
                                                        margin=xy_margin), position, pred.r0, float(human.speed))
                        spacing = 1.0 / (nb - 1)
                        inside = np.mean([bound_occ.contains(pos[valid, k], t) for k, t in enumerate(times)])
                        least_inside = np.mean([occ.contains(pos[valid, k], t) for k, t in enumerate(times)])
                        rows.append({
                            "model": name, "prior": prior, "mode": mode, "cell_m": cell, "belief_cells": nb,
                            "raw_lag_m": worst_sticks_out(ref_sets, raw),
                            "lag_rate": lag_rate(ref_sets, refs[REF_CHECK_CELLS][0], raw, times, float(human.speed),
                                                 spacing),
                            "out_xy_margin_m": worst_sticks_out(ref_sets, xy_only.sets),
                            "out_bound_m": worst_sticks_out(ref_sets, bound_occ.sets),
                            "out_halved_m": worst_sticks_out(ref_sets, halved_occ.sets),
                            "out_least_m": worst_sticks_out(ref_sets, occ.sets),
                            "bound_margin_T_m": float(bound.last_belief_margins[-1]),
                            "halved_margin_T_m": float(halved.last_belief_margins[-1]),
                            "least_margin_T_m": float(pred.last_belief_margins[-1]),
                            "safety_needed": needed_safety(ref_sets, refs[REF_CHECK_CELLS][0], raw,
                                                           halved.last_belief_margins / HALVED_SAFETY)
                            if nb >= 2 * HALVED_MIN_CELLS - 1 else float("nan"),
                            "mc_inside": float(inside), "least_mc_inside": float(least_inside),
                            "bound_area_T_m2": float(bound_occ.sets[-1].area),
                            "halved_area_T_m2": float(halved_occ.sets[-1].area),
                            "least_area_T_m2": float(occ.sets[-1].area),
                            "xy_margin_area_T_m2": float(xy_only.sets[-1].area),
                            "ref_area_T_m2": float(ref_sets[-1].area), "ref_conv_m": ref_conv,
                            "bound_cpu_s": bound_cpu, "least_cpu_s": cpu, "ref_cpu_s": ref_cpu,
                            "edge_marked": refs_marked + sum(o.truncated_from is not None
                                                             for o in (bound_occ, halved_occ, occ))})
                        print(rows[-1], file=sys.stderr, flush=True)
    emit("BA-FRS belief resolution of the shipped configurations vs converged references", rows, args.json,
         meta={"interval": 0.2, "reference": f"{REF_BELIEF_CELLS} belief cells +-{REF_HALFWIDTH}, same xy cell",
               "reference_check": f"{REF_CHECK_CELLS} belief cells",
               "belief_lag_rate": reach.belief_resolution.BELIEF_LAG_RATE,
               "belief_safety": reach.belief_resolution.BELIEF_SAFETY, "halved_safety": HALVED_SAFETY,
               "mc_paths": args.paths})
    return rows


def intervals(args):
    """The belief-interval study on the paper grid (xy cell 0.1 m, 1.5 s) against a 161-cell reference."""
    human = reach.GoalDirectedHuman(goals=[(2.0, 2.0), (2.0, -2.0)], speed=0.6, sigma=np.pi / 4)
    cases = [(0.8, 0.2)] if args.quick else [(0.9, 0.2), (0.8, 0.05), (0.5, 0.1)]
    configs = [(41, 0.1), (41, 0.2), (81, 0.1)] if args.quick else [(21, 0.1), (41, 0.1), (41, 0.15), (41, 0.2),
                                                                    (61, 0.15), (81, 0.1), (81, 0.2)]
    rows = []
    rng = np.random.default_rng(0)
    for prior, delta in cases:
        belief = (prior, 1 - prior)
        ref = reach.BAFRSPredictor(human, delta=delta, belief_cells=161, belief_halfwidth=0.1).predict(
            (0.0, 0.0), belief, TIMES)
        paths = reach.sample_delta_likely_paths(human, (0.0, 0.0), belief, TIMES, delta, n=400, rng=rng)
        pos = paths[0] if isinstance(paths, tuple) else paths
        for nb, hw in configs:
            pred = reach.BAFRSPredictor(human, delta=delta, belief_cells=nb, belief_halfwidth=hw, belief_margin=0.0)
            t0 = time.perf_counter()
            occ = pred.predict((0.0, 0.0), belief, TIMES)
            wall = time.perf_counter() - t0
            inside = np.mean([occ.contains(pos[:, k], t) for k, t in enumerate(TIMES)])
            rows.append({
                "prior": prior, "delta": delta, "belief_cells": nb, "interval": hw,
                "missed_ref_area_m2": max(ref.sets[k].difference(occ.sets[k]).area for k in range(len(TIMES))),
                "ref_sticks_out_m": sticks_out(ref.sets[-1], occ.sets[-1]),
                "mc_inside": float(inside),
                "area_T_m2": float(occ.sets[-1].area), "ref_area_T_m2": float(ref.sets[-1].area),
                "wall_s": wall,
            })
    emit("BA-FRS belief resolution and interval vs a 161-cell reference (xy margin only)", rows, args.json,
         meta={"xy_cell_m": 0.1, "margin_m": 0.1, "horizon_s": 1.5})


def main(argv=None):
    ap = parser(__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="a small run: the two-goal model, prior 0.5, set mode, xy cell 0.25 m, 11 and 21 belief cells")
    ap.add_argument("--tightness", action="store_true", help="the tightness study instead (see above)")
    ap.add_argument("--cost", action="store_true", help="the CPU cost of the belief allowances instead (see above)")
    ap.add_argument("--intervals", action="store_true",
                    help="also the belief-interval study on the paper grid (the table behind the ±0.2 default)")
    ap.add_argument("--models", default="two_goal,observed", help="comma-separated: two_goal, observed")
    ap.add_argument("--cells", default=",".join(map(str, USER_CELLS)), help="xy cells, m, comma-separated")
    ap.add_argument("--priors", default=",".join(map(str, USER_PRIORS)), help="P(first hypothesis), comma-separated")
    ap.add_argument("--modes", default=",".join(USER_MODES), help="set, tube")
    ap.add_argument("--belief-cells", default=",".join(map(str, USER_BELIEF_CELLS)), help="comma-separated")
    ap.add_argument("--gamma", type=float, default=None, help="observation rate, 1/s (default 1)")
    ap.add_argument("--paths", type=int, default=200, help="Monte-Carlo δ-likely paths per model and prior")
    args = ap.parse_args(argv)
    if args.tightness:
        return tightness(args)
    if args.cost:
        return cost(args)
    if args.quick:
        args.models, args.cells, args.priors, args.modes, args.belief_cells, args.paths = \
            "two_goal", "0.25", "0.5", "set", "11,21", 100
    users(args)
    if args.intervals:
        intervals(args)
    write_docs(args, "study_bafrs_resolution")


if __name__ == "__main__":
    main()
