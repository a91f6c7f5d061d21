"""The BA-FRS with a speed band [v_lo, v_hi] against analytic sets and Monte-Carlo paths."""
import math

import numpy as np
import pytest
import shapely

import reach
from reach.errors import ModelError

R0 = 0.3
CELL = 0.1


def _predict(human, belief, times, delta, gamma=0.0, n_headings=72, **kw):
    pred = reach.BAFRSPredictor(human, delta=delta, gamma=gamma, cell=CELL, r0=R0, belief_cells=11,
                                n_headings=n_headings, clip=False, **kw)
    return pred, pred.predict((0.0, 0.0), belief, times)


def test_all_headings_allowed_gives_the_disk_of_the_top_speed():
    # irrational only (P(rational) <= 0.3 with gamma = 0): the uniform density 0.7 / 2 pi > delta everywhere
    human = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, min_speed=0.4, nominal_heading=0.0)
    times = np.linspace(0.0, 1.6, 5)
    pred, occ = _predict(human, (0.1, 0.9), times, delta=0.05)
    margin = reach.default_margin(pred.last_solution.grid, (0, 1), "set")
    for t, g in zip(times[1:], occ.sets[1:]):
        r = R0 + 1.0 * t
        inner = shapely.Point(0, 0).buffer(r - CELL, quad_segs=64)
        outer = shapely.Point(0, 0).buffer(r + margin + CELL, quad_segs=64)
        assert g.contains(inner), f"t = {t}: the set misses part of the disk of radius {r:.2f} m"
        assert outer.contains(g), f"t = {t}: the set reaches beyond the disk of radius {r:.2f} m + margin"


def _stadium(v_lo, v_hi, t, heading, r):
    e = np.array([math.cos(heading), math.sin(heading)])
    seg = shapely.LineString([tuple(v_lo * t * e), tuple(v_hi * t * e)])
    return seg.buffer(r, quad_segs=64)


@pytest.mark.parametrize("heading", [0.0, 0.7])
def test_one_allowed_heading_gives_the_stadium_of_the_band(heading):
    # rational with a tiny spread, delta high: only headings within a few degrees of u* are allowed
    v_lo, v_hi = 0.5, 1.0
    sigma, n_headings = 0.01, 360
    human = reach.RationalIrrationalHuman(sigma=sigma, speed=v_hi, min_speed=v_lo, nominal_heading=heading)
    times = np.linspace(0.0, 2.0, 6)
    delta = 5.0
    pred, occ = _predict(human, (0.9, 0.1), times, delta=delta, n_headings=n_headings)
    margin = reach.default_margin(pred.last_solution.grid, (0, 1), "set")
    # the allowed half-width: where the rational density (P <= 1) reaches delta, plus one heading spacing
    half = sigma * math.sqrt(2 * math.log(1.0 / (math.sqrt(2 * math.pi) * sigma * delta))) + 2 * math.pi / n_headings
    for t, g in zip(times[1:], occ.sets[1:]):
        inner = _stadium(v_lo, v_hi, t, heading, R0 - CELL)
        lateral = v_hi * t * math.sin(half)
        outer = _stadium(v_lo, v_hi, t, heading, R0 + margin + CELL + lateral)
        assert g.contains(inner), f"t = {t}: the set misses part of the stadium"
        assert outer.contains(g), f"t = {t}: the set reaches beyond the stadium"
        if v_lo * t > 2 * R0 + 3 * CELL:
            # the slowest walker has left its start: the start disk is not in the set
            assert not g.intersects(shapely.Point(0, 0).buffer(R0 - (v_lo * t - 2 * R0 - 3 * CELL) / 2)), t
            assert not g.contains(shapely.Point(0, 0))


def band_paths(human, belief, times, delta, gamma, v_lo, v_hi, n=400, seed=0, dt=0.01):
    """Monte-Carlo paths whose heading is δ-likely under the current belief at every instant and whose speed lies
    in [v_lo, v_hi], written independently of reach.bafrs (headings on a 0.5 degree circle, explicit Euler belief).

    A third of the paths walk at v_lo, a third at v_hi, a third redraw a uniform speed every 0.1 s; half steer
    toward a fixed random direction, half redraw a random allowed heading every 0.1 s. Returns (n, T, 2)."""
    rng = np.random.default_rng(seed)
    heads = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    x = np.zeros((n, 2))
    b = np.tile(np.asarray(belief, float), (n, 1))
    target = rng.uniform(-np.pi, np.pi, n)
    steer = np.arange(n) % 2 == 0
    speed_kind = np.arange(n) % 3
    current = target.copy()
    speed = np.where(speed_kind == 0, v_lo, v_hi).astype(float)
    out = np.empty((n, len(times), 2))
    out[:, 0] = x
    t, k, last_draw = times[0], 1, -1.0
    while k < len(times):
        L = human.likelihood(heads, x)
        mix = np.einsum("nhk,nk->nh", L, b)
        allowed = mix >= delta
        if t - last_draw >= 0.1 - 1e-12:
            last_draw = t
            r = rng.random((n, len(heads))) * allowed
            current = np.where(steer, current, heads[np.argmax(r, axis=1)])
            speed = np.where(speed_kind == 2, rng.uniform(v_lo, v_hi, n), speed)
        dist = np.abs(np.angle(np.exp(1j * (heads[None, :] - current[:, None]))))
        j = np.argmin(np.where(allowed, dist, np.inf), axis=1)
        u = heads[j]
        lj = L[np.arange(n), j]
        post = lj * b / np.sum(lj * b, axis=1, keepdims=True)
        h = min(dt, times[k] - t)
        x = x + h * speed[:, None] * np.stack([np.cos(u), np.sin(u)], 1)
        b = b + h * gamma * (post - b)
        t += h
        if t >= times[k] - 1e-12:
            out[:, k] = x
            k += 1
    return out


def test_contains_band_monte_carlo_paths():
    v_lo, v_hi, delta, gamma = 0.3, 1.0, 0.15, 1.0
    human = reach.RationalIrrationalHuman(sigma=0.5, speed=v_hi, min_speed=v_lo, nominal_heading=0.3)
    times = np.linspace(0.0, 1.6, 9)
    pred = reach.BAFRSPredictor(human, delta=delta, gamma=gamma, cell=CELL, r0=0.15, belief_cells=21, clip=False)
    occ = pred.predict((0.0, 0.0), (0.7, 0.3), times)
    paths = band_paths(human, (0.7, 0.3), times, delta, gamma, v_lo, v_hi, n=300, seed=3)
    inside = np.array([occ.contains(paths[:, k], t) for k, t in enumerate(times)])
    assert inside.mean() >= 0.99, f"only {inside.mean():.3f} of the band paths' points inside"
    assert inside[-1].mean() >= 0.99
    # the band is real: some paths are slower than the single-speed model allows, and those are held too
    slow = np.hypot(*paths[:, -1].T) < 0.5 * v_hi * times[-1]
    assert slow.sum() > 20 and inside[-1][slow].all()


def test_one_speed_band_is_the_single_speed_model_exactly():
    times = np.linspace(0.0, 1.2, 4)
    one = reach.RationalIrrationalHuman(sigma=0.3, speed=0.8, nominal_heading=0.2)
    band = reach.RationalIrrationalHuman(sigma=0.3, speed=0.8, nominal_heading=0.2, min_speed=0.8)
    assert band.min_speed == one.min_speed == 0.8
    a = reach.BAFRSPredictor(one, delta=0.1, cell=0.2, r0=0.2, belief_cells=7).solve((0, 0), (0.8, 0.2), times)
    b = reach.BAFRSPredictor(band, delta=0.1, cell=0.2, r0=0.2, belief_cells=7).solve((0, 0), (0.8, 0.2), times)
    assert np.array_equal(a.values, b.values)


def test_lower_speed_band_shrinks_the_set_behind_only():
    times = np.linspace(0.0, 1.6, 3)
    kw = {"delta": 0.3, "cell": 0.1, "r0": 0.15, "belief_cells": 21, "clip": False}
    one = reach.BAFRSPredictor(reach.RationalIrrationalHuman(sigma=0.2, speed=1.0), **kw)
    band = reach.BAFRSPredictor(reach.RationalIrrationalHuman(sigma=0.2, speed=1.0, min_speed=0.0), **kw)
    a = one.predict((0, 0), (0.9, 0.1), times).sets[-1]
    b = band.predict((0, 0), (0.9, 0.1), times).sets[-1]
    # a band down to standing still holds every position the single speed reaches, and the start
    assert b.buffer(1e-3).contains(a)
    assert b.contains(shapely.Point(0, 0)) and not a.contains(shapely.Point(0, 0))


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan"), True])
def test_bad_min_speed_is_refused(bad):
    with pytest.raises(ModelError, match="min_speed"):
        reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, min_speed=bad)


def test_observed_heading_keeps_the_band():
    model = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, min_speed=0.4)
    turned = reach.online.with_nominal_heading(model, 1.0)
    assert (turned.min_speed, turned.speed, turned.nominal_heading) == (0.4, 1.0, 1.0)


def test_the_symmetry_cache_keeps_the_band(tmp_path):
    band = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, min_speed=0.5, nominal_heading=0.4)
    one = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=0.4)
    # without the belief-resolution allowance (on 7 belief cells it nearly fills the full FRS, hiding the band)
    opts = {"delta": 0.1, "cell": 0.2, "r0": 0.2, "belief_cells": 7, "cache_dir": tmp_path, "persist": False,
            "belief_margin": 0.0}
    cb, c1 = reach.CachedBAFRSPredictor(band, **opts), reach.CachedBAFRSPredictor(one, **opts)
    times = np.linspace(0.0, 1.6, 3)
    assert cb.cache_key(times) != c1.cache_key(times)
    assert cb.direct.human.min_speed == 0.5
    # the cached set holds the direct band solve at the model's heading (a rigid motion of the canonical one)
    direct = reach.BAFRSPredictor(band, delta=0.1, cell=0.2, r0=0.2, belief_cells=7,
                                  belief_margin=0.0).predict((0, 0), (0.9, 0.1), times)
    cached = cb.predict((0, 0), (0.9, 0.1), times)
    for g, d in zip(cached.sets[1:], direct.sets[1:]):
        assert g.buffer(0.2).contains(d)
    # and it is the band's set, not the single speed's: that one is missing the slower walkers
    single = c1.predict((0, 0), (0.9, 0.1), times)
    assert not single.sets[-1].buffer(0.2).contains(direct.sets[-1])
