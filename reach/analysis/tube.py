"""The backward reachable tube of the target set and its arrival-time field."""
from __future__ import annotations

import math
import time as _time

import numpy as np

from ..solver import solve
from .results import HJValues


def _interp_point(grid, values, point):
    """Multilinear interpolation of grid values (*shape) at one point (clamped to the grid)."""
    idx, wts = [], []
    for d in range(grid.ndim):
        s = (point[d] - grid.lo[d]) / grid.spacing[d]
        s = min(max(s, 0.0), grid.shape[d] - 1.0)
        i = min(int(math.floor(s)), grid.shape[d] - 2)
        idx.append(i)
        wts.append(s - i)
    out = 0.0
    for corner in range(1 << grid.ndim):
        w = 1.0
        ii = []
        for d in range(grid.ndim):
            bit = (corner >> d) & 1
            w *= wts[d] if bit else 1.0 - wts[d]
            ii.append(idx[d] + bit)
        if w:
            out += w * values[tuple(ii)]
    return out


def _tube(system, grid, l0, z0, horizon, output_dt, settings, keep_all, n_snapshots, extra):
    """Backward reachable tube of {l0 <= 0} up to `horizon`, in chunks of output times.

    Returns HJValues; stops early once z0 is reached and the tube has run `extra` (fraction) longer, so that the
    arrival field is known around z0's optimal path.
    """
    n_out = max(1, int(math.ceil(horizon / output_dt - 1e-9)))
    times = np.minimum(np.arange(n_out + 1) * output_dt, horizon)
    arrival = np.where(l0 <= 0, 0.0, np.inf)
    prev = np.array(l0, dtype=float)
    w_prev = _interp_point(grid, prev, z0)
    point_t, point_w = [0.0], [w_prev]
    store_t, store_v = [0.0], [prev.astype(np.float32) if not keep_all else prev.copy()]
    snap_every = max(1, (len(times) - 1) // max(n_snapshots - 1, 1))
    hit, stop_at = None, horizon
    chunk = 25
    k = 0
    stats = {"steps": 0, "solve_calls": 0, "wall": 0.0}
    t0 = _time.perf_counter()
    V = prev
    while k < len(times) - 1 and times[k] < stop_at - 1e-12:
        sel = times[k:min(k + chunk, len(times) - 1) + 1]
        sel = sel[sel <= stop_at + output_dt * 0.5 + 1e-12] if hit is not None else sel
        if len(sel) < 2:
            break
        sol = solve(system, grid, V, sel - sel[0], settings)
        stats["steps"] += sol.stats.get("steps", 0)
        stats["solve_calls"] += 1
        for j in range(1, len(sel)):
            cur = sol.values[j]
            tk, tprev = sel[j], sel[j - 1]
            new = np.isinf(arrival) & (cur <= 0)
            if new.any():
                pv = prev[new]
                cv = cur[new]
                frac = np.where(pv > 0, pv / np.maximum(pv - cv, 1e-300), 1.0)
                arrival[new] = tprev + (tk - tprev) * np.clip(frac, 0.0, 1.0)
            w = _interp_point(grid, cur, z0)
            point_t.append(tk)
            point_w.append(w)
            if hit is None and w <= 0:
                hit = tprev + (tk - tprev) * (w_prev / (w_prev - w) if w_prev > w else 1.0)
                stop_at = min(horizon, max(hit * (1.0 + extra), hit + 5 * output_dt))
            w_prev = w
            prev = cur
            idx = k + j
            if keep_all:
                store_t.append(tk)
                store_v.append(cur.copy())
            elif idx % snap_every == 0:
                store_t.append(tk)
                store_v.append(cur.astype(np.float32))
        V = sol.values[-1]
        k += len(sel) - 1
        del sol
    stats["wall"] = _time.perf_counter() - t0
    if not keep_all and store_t[-1] != point_t[-1]:
        store_t.append(point_t[-1])
        store_v.append(prev.astype(np.float32))
    return HJValues(control=system.control, grid=grid, times=np.array(store_t), values=np.array(store_v),
                    arrival=arrival, final=np.array(prev), final_time=float(point_t[-1]),
                    point_times=np.array(point_t), point_values=np.array(point_w), stats=stats), hit
