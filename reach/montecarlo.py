"""Monte-Carlo samplers of a human model: paths under its stochastic policy, and paths that stay δ-likely.

`sample_trajectories` draws what the model says a person does (λ fixed per path, a fresh heading every
`heading_resample_dt` seconds): the reference for the Bayesian predictor. `sample_delta_likely_paths` draws
paths whose heading is δ-likely under the current belief at every instant while the belief follows
dP/dt = gamma (P+(u) - P) + k(P): every such path lies in the true BA-FRS, so its points are the reference
for containment tests of the BA-FRS predictor. Both are vectorised over paths.
"""
from __future__ import annotations

import math

import numpy as np

from .belief_checks import _check_gamma, validate_belief_vector
from .beliefs import observation_flow
from .intrinsic import IntrinsicChange, _check_intrinsic
from .controls import _check_delta, allowed_arcs_many, default_samples
from .errors import ModelError
from .angles import wrap_angle
from .human_model import HumanModel
from .model_inputs import as_positions

DEFAULT_HEADING_DT = 0.1  # s; the person redraws a heading this often (shared with reach.BayesPredictor)
DEFAULT_STRATEGIES = {"uniform": 0.2, "switching": 0.25, "edge": 0.25, "goal": 0.15, "constant": 0.15}
_TIME_TOL = 1e-9


def _check_times(times) -> np.ndarray:
    t = np.asarray(times, dtype=float).reshape(-1)
    if len(t) < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ModelError(f"times must be finite and strictly increasing (seconds), got {times!r}")
    return t


def _check_count(n) -> int:
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ModelError(f"the number of paths n must be a positive integer, got {n!r}")
    return int(n)


def _check_duration(value, name: str) -> float:
    if not (np.ndim(value) == 0 and np.isfinite(value) and value > 0):
        raise ModelError(f"{name} must be a positive duration (s), got {value!r}")
    return float(value)


def _rng(rng):
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def initial_positions(position, n: int, radius: float, rng) -> np.ndarray:
    """n start points (n, 2): the position itself, or uniform on the disk of `radius` metres around it."""
    pos = as_positions(position, "position")
    if len(pos) != 1:
        raise ModelError(f"one start position is needed, got {len(pos)}")
    if not (np.isfinite(radius) and radius >= 0):
        raise ModelError(f"initial_radius must be finite and non-negative (m), got {radius!r}")
    start = np.repeat(pos, n, axis=0)
    if radius > 0:
        r = radius * np.sqrt(rng.uniform(0.0, 1.0, n))
        a = rng.uniform(-math.pi, math.pi, n)
        start += np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    return start


def sample_trajectories(model: HumanModel, position, belief, times, n: int = 1000, rng=None,
                        heading_resample_dt: float = DEFAULT_HEADING_DT, initial_radius: float = 0.0,
                        return_lambdas: bool = False):
    """Paths of the model's own policy.

    Each path draws a heading from P(. | x; λ) at times[0] + k heading_resample_dt and holds it until the
    next draw.

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses, speed in m/s).
    position : array_like, shape (2,)
        Start, m.
    belief : int or array_like, shape (K,)
        An integer λ (every path uses it) or a belief from which each path draws its λ once (a static λ).
    times : array_like, shape (T,)
        Output times, s, strictly increasing; times[0] is the start.
    n : int
        Number of paths.
    rng : numpy.random.Generator or int, optional
        Random number generator or seed.
    heading_resample_dt : float
        Period of the heading draws, s, > 0.
    initial_radius : float
        Starts uniformly on the disk of this radius around `position`, m; 0 starts every path at `position`.
    return_lambdas : bool
        Also return each path's λ.

    Returns
    -------
    positions : numpy.ndarray, shape (n, T, 2)
        Positions at `times`, m.
    lambdas : numpy.ndarray of int, shape (n,)
        Each path's hypothesis; only with `return_lambdas`.

    Raises
    ------
    ModelError
        When the model, belief, times or counts are invalid.
    """
    if not isinstance(model, HumanModel):
        raise ModelError(f"model must be a HumanModel, got {model!r}")
    rng = _rng(rng)
    n = _check_count(n)
    t = _check_times(times)
    dt_h = _check_duration(heading_resample_dt, "heading_resample_dt")
    if isinstance(belief, (int, np.integer)) and not isinstance(belief, (bool, np.bool_)):
        lams = np.full(n, model._check_lambda(belief), dtype=np.int64)
    else:
        b = validate_belief_vector(belief, model.n_lambda)
        lams = rng.choice(model.n_lambda, size=n, p=b)
    pos = initial_positions(position, n, initial_radius, rng)

    n_draws = int(math.floor((t[-1] - t[0]) / dt_h + _TIME_TOL)) + 1
    draws = t[0] + dt_h * np.arange(n_draws)
    events = np.union1d(draws, t)
    # merge event times closer than the tolerance
    events = events[np.r_[True, np.diff(events) > _TIME_TOL]]
    is_draw = np.min(np.abs(events[:, None] - draws[None, :]), axis=1) <= _TIME_TOL
    out_index = np.searchsorted(events, t - _TIME_TOL)

    out = np.empty((n, len(t), 2))
    heading = np.zeros(n)
    k_out = 0
    for k, te in enumerate(events):
        if k > 0:
            step = (te - events[k - 1]) * model.speed
            pos = pos + step * np.stack([np.cos(heading), np.sin(heading)], axis=1)
        while k_out < len(t) and out_index[k_out] == k:
            out[:, k_out] = pos
            k_out += 1
        if is_draw[k]:
            heading = model.sample_headings(pos, lams, rng)
    return (out, lams) if return_lambdas else out


def sample_delta_likely_paths(model: HumanModel, position, belief, times, delta: float, gamma: float = 1.0,
                              n: int = 1000, rng=None, *, substep: float = 0.02, n_samples: int | None = None,
                              strategies: dict | None = None, hold: float = DEFAULT_HEADING_DT,
                              switch_mean: float = 0.3, edge_margin: float = 0.005,
                              intrinsic: IntrinsicChange | None = None, initial_radius: float = 0.0,
                              return_info: bool = False):
    """Paths whose heading is δ-likely under the current belief at every instant.

    Along each path the belief follows dP/dt = gamma (P+(u) - P) + k(P) exactly for the held heading over each
    substep (<= `substep` s), and the heading chosen at the start of a substep lies in the allowed arcs of the
    current (position, belief), at least `edge_margin` rad inside their ends, so every path lies in the true
    BA-FRS (up to the O(substep) drift of the arcs within a substep). Heading policies, mixed over the paths by
    the weights `strategies` (default `DEFAULT_STRATEGIES`):

    - "uniform": uniform on the allowed set, redrawn every `hold` s (held, projected onto the set, in between);
    - "switching": at random times (exponential, mean `switch_mean` s) switch between a uniform draw held
      fixed and following one arc end;
    - "edge": follow one end of an arc (lower or upper, drawn per path): the extreme belief moves;
    - "goal": walk toward one hypothesis's mode heading (λ drawn uniformly per path), projected onto the set;
    - "constant": one heading drawn at the start and held (projected onto the set when it leaves it).

    The allowed arcs are found on `n_samples` headings (default: `reach.controls.default_samples`); an arc
    narrower than a sample may be missed, which only leaves a path fewer choices (it stays δ-likely).
    A heading that would fall below δ by the end of its substep (the arcs move with the position) is moved
    further inside (margins x4, x16, x64) before it is used. Where the allowed set vanishes (δ above the
    density's peak, e.g. walking between two goals whose directions spread apart) a path cannot stay
    δ-likely: it is flagged invalid from then on, and stands still with its belief unchanged while no heading
    is allowed. Containment tests should use the valid paths: their held heading has density >= δ at the
    start and at the end of every substep. (Validity is checked on the model's density itself, so an arc end
    found slightly wrong by the sampling cannot make a path count as valid.)

    Parameters
    ----------
    model : HumanModel
        The heading model (K hypotheses, speed in m/s).
    position : array_like, shape (2,)
        Start, m.
    belief : array_like, shape (K,)
        Belief at the start.
    times : array_like, shape (T,)
        Output times, s, strictly increasing; times[0] is the start.
    delta : float
        Density threshold δ >= 0, 1/rad.
    gamma : float
        Observation rate, 1/s.
    n : int
        Number of paths.
    rng : numpy.random.Generator or int, optional
        Random number generator or seed.
    substep : float
        Longest substep, s.
    n_samples : int, optional
        Headings on which the allowed arcs are found; default `reach.controls.default_samples`.
    strategies : dict, optional
        Weights of the heading policies by name; default `DEFAULT_STRATEGIES`.
    hold : float
        Redraw period of the "uniform" policy, s.
    switch_mean : float
        Mean time between switches of the "switching" policy, s.
    edge_margin : float
        How far inside the arc ends a heading is chosen, rad.
    intrinsic : IntrinsicChange, optional
        Intrinsic change k(P) of the belief; default none.
    initial_radius : float
        Starts uniformly on the disk of this radius around `position`, m.
    return_info : bool
        Also return the info dict.

    Returns
    -------
    positions : numpy.ndarray, shape (n, T, 2)
        Positions at `times`, m.
    beliefs : numpy.ndarray, shape (n, T, K)
        Beliefs at `times`.
    info : dict
        Only with `return_info`: "strategy" (n,) names, "valid" (n,) bools, and "worst_end_ratio", the smallest
        density / δ of a valid path's held heading at the end of a substep (>= 1).

    Raises
    ------
    ModelError
        When the model, belief, times, δ or another option is invalid.
    """
    if not isinstance(model, HumanModel):
        raise ModelError(f"model must be a HumanModel, got {model!r}")
    rng = _rng(rng)
    n = _check_count(n)
    t = _check_times(times)
    delta = _check_delta(delta)
    gamma = _check_gamma(gamma)
    intrinsic = _check_intrinsic(intrinsic, model.n_lambda)
    substep = _check_duration(substep, "substep")
    hold = _check_duration(hold, "hold")
    switch_mean = _check_duration(switch_mean, "switch_mean")
    if not (np.isfinite(edge_margin) and edge_margin >= 0):
        raise ModelError(f"edge_margin must be finite and non-negative (rad), got {edge_margin!r}")
    b0 = validate_belief_vector(belief, model.n_lambda)
    weights = dict(DEFAULT_STRATEGIES if strategies is None else strategies)
    unknown = set(weights) - set(DEFAULT_STRATEGIES)
    if unknown or not weights or any(not (np.isfinite(w) and w >= 0) for w in weights.values()) \
            or sum(weights.values()) <= 0:
        raise ModelError(f"strategies must map names in {sorted(DEFAULT_STRATEGIES)} to non-negative weights, "
                         f"got {strategies!r}")
    if n_samples is None:
        n_samples = default_samples(model)
    names = sorted(weights)
    probs = np.array([weights[k] for k in names], dtype=float)
    kind = rng.choice(len(names), size=n, p=probs / probs.sum())
    code = {name: i for i, name in enumerate(names)}
    is_kind = {name: kind == code[name] if name in code else np.zeros(n, bool) for name in DEFAULT_STRATEGIES}

    pos = initial_positions(position, n, initial_radius, rng)
    P = np.repeat(b0[None, :], n, axis=0)
    arcs = allowed_arcs_many(model, P, pos, delta, n_samples=n_samples, tol=1e-9, refine_peaks=False)
    if not np.any(arcs.counts > 0):
        raise ModelError(f"no heading is δ-likely at the start (δ = {delta:g} 1/rad exceeds the peak of the heading "
                         f"density at {np.asarray(position).tolist()} under belief {b0.tolist()})")
    heading = arcs.sample_uniform(rng, edge_margin)
    constant_target = heading.copy()
    side = rng.integers(0, 2, n)  # 0: follow lower arc ends, 1: upper
    following_edge = is_kind["edge"].copy()
    next_switch = np.where(is_kind["switching"], rng.exponential(switch_mean, n), np.inf)
    next_redraw = t[0] + hold
    goal_lam = rng.integers(0, model.n_lambda, n)
    rows = np.arange(n)

    valid = np.ones(n, dtype=bool)
    worst_ratio = np.inf
    out_pos = np.empty((n, len(t), 2))
    out_bel = np.empty((n, len(t), model.n_lambda))
    out_pos[:, 0], out_bel[:, 0] = pos, P
    now = t[0]
    for i in range(1, len(t)):
        n_sub = max(1, int(math.ceil((t[i] - t[i - 1]) / substep - 1e-9)))
        h = (t[i] - t[i - 1]) / n_sub
        for s in range(n_sub):
            if not (i == 1 and s == 0):
                arcs = allowed_arcs_many(model, P, pos, delta, n_samples=n_samples, tol=1e-9, refine_peaks=False)
            desired = heading.copy()
            desired[is_kind["constant"]] = constant_target[is_kind["constant"]]
            # uniform: redraw on the whole set every `hold` seconds
            if now >= next_redraw - _TIME_TOL:
                redraw = is_kind["uniform"]
                desired[redraw] = arcs.sample_uniform(rng, edge_margin)[redraw]
                next_redraw += hold
            # switching: flip between a held uniform draw and following an arc end
            switch = now >= next_switch
            if switch.any():
                to_edge = switch & (rng.uniform(size=n) < 0.5)
                to_hold = switch & ~to_edge
                following_edge[switch] = to_edge[switch]
                side[to_edge] = rng.integers(0, 2, int(to_edge.sum()))
                desired[to_hold] = arcs.sample_uniform(rng, edge_margin)[to_hold]
                next_switch[switch] = now + rng.exponential(switch_mean, int(switch.sum()))
            # goal: the chosen hypothesis's mode heading (none, e.g. uniform: follow an arc end instead)
            goal_paths = is_kind["goal"]
            if goal_paths.any():
                mode = model.mean_headings(pos[goal_paths])[np.arange(goal_paths.sum()), goal_lam[goal_paths]]
                ok = np.isfinite(mode)
                idx = np.nonzero(goal_paths)[0]
                desired[idx[ok]] = mode[ok]
                following_edge[idx[~ok]] = True
            # edge followers: the end of their side nearest to their current heading
            if following_edge.any():
                lower, upper = arcs.edges(edge_margin)
                ends = np.where(side[:, None] == 0, lower, upper)
                dist = np.abs(wrap_angle(heading[:, None] - ends))
                dist = np.where(np.isfinite(ends), dist, np.inf)
                k = np.argmin(dist, axis=1)
                edge = ends[rows, k]
                use = following_edge & np.isfinite(edge)
                desired[use] = edge[use]
            heading_new = arcs.project(desired, edge_margin)
            moving = np.isfinite(heading_new)
            valid &= moving
            heading = np.where(moving, heading_new, heading)
            if moving.any():
                mv = np.nonzero(moving)[0]
                # the heading must stay δ-likely over the whole substep: where it is not at the substep's end
                # (the arcs moved with the position), move it further inside and try again
                for attempt in range(4):
                    new_pos, new_P, start_density, end_density = _advance(model, pos[mv], P[mv], heading[mv], h,
                                                                          gamma, intrinsic)
                    late = end_density < delta
                    if not late.any() or attempt == 3:
                        break
                    wider = arcs.subset(mv[late]).project(desired[mv[late]], edge_margin * 4 ** (attempt + 1))
                    heading[mv[late]] = np.where(np.isfinite(wider), wider, heading[mv[late]])
                if delta > 0:
                    ratio = end_density / delta
                    valid[mv[(ratio < 1.0) | (start_density < delta)]] = False
                    worst_ratio = min(worst_ratio, float(np.min(ratio[valid[mv]], initial=np.inf)))
                pos[mv], P[mv] = new_pos, new_P
            now = t[i - 1] + (s + 1) * h
        out_pos[:, i], out_bel[:, i] = pos, P
    if return_info:
        info = {"strategy": np.array(names, dtype=object)[kind], "valid": valid, "worst_end_ratio": worst_ratio}
        return out_pos, out_bel, info
    return out_pos, out_bel


def _advance(model: HumanModel, pos, P, heading, h: float, gamma: float, intrinsic):
    """One substep with held headings: new positions, beliefs (exact flow; Strang splitting with k), and the
    mixture density of the held heading at the start and at the new state."""
    lik = model.likelihood_at(heading, pos)
    start_density = np.einsum("nk,nk->n", lik, P)
    if intrinsic is not None:
        P = intrinsic.flow(P, h / 2)
    P = observation_flow(P, lik, gamma * h)
    if intrinsic is not None:
        P = np.clip(intrinsic.flow(P, h / 2), 0.0, None)
        P = P / P.sum(axis=1, keepdims=True)
    new_pos = pos + model.speed * h * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    end_density = np.einsum("nk,nk->n", model.likelihood_at(heading, new_pos), P)
    return new_pos, P, start_density, end_density
