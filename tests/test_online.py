"""reach.OnlinePredictor: the closed loop's per-person bookkeeping, checked against an independent
re-implementation of the bookkeeping simulate.py did before it used OnlinePredictor, on the shipped scenarios."""
import math

import numpy as np
import pytest
import shapely

import reach
from reach.online import ObservationError
from safeplan import list_scenarios, load_scenario
from safeplan.agents import make_agents
from safeplan.factory import build_predictor


def _heading(p, q):
    d = np.asarray(q, float) - np.asarray(p, float)
    return None if math.hypot(d[0], d[1]) < 0.01 else math.atan2(d[1], d[0])


def old_bookkeeping(human, agent, step_times, sense_dt, gamma):
    """The per-person loop of the old simulate.py (`_Person` + `_observe_and_predict`), re-implemented with
    reach.BeliefTracker and the scenario's ModelConfig.build: per step (position or None, belief, model)."""
    observed_model = human.model.kind == "rational_irrational" and human.model.nominal == "observed"
    tracker = reach.BeliefTracker(human.model.build(), human.model.prior, gamma=gamma)
    last_t = last_pos = last_heading = None
    out = []
    for t in step_times:
        if last_t is None:
            obs_t = [t]
        else:
            n = max(1, int(math.ceil((t - last_t) / sense_dt - 1e-9)))
            obs_t = list(last_t + (t - last_t) * np.arange(1, n + 1) / n)
        for to in obs_t:
            if not agent.active(to):
                last_t, last_pos = to, None
                continue
            p = agent.position_at(to)
            if last_pos is not None:
                h = _heading(last_pos, p)
                if h is not None:
                    if observed_model:
                        if last_heading is not None:
                            tracker.model = human.model.build(last_heading)
                            tracker.observe(last_pos, h, to - last_t)
                        tracker.model = human.model.build(h)
                    else:
                        tracker.observe(last_pos, h, to - last_t)
                    last_heading = h
            last_t, last_pos = to, p
        out.append((None if last_pos is None else last_pos.copy(), tracker.belief, tracker.model))
    return out


def drive(online, agent, step_times, sense_dt):
    """The new closed loop's observations (safeplan.simulate._observe_and_predict) into one OnlinePredictor."""
    out = []
    for t in step_times:
        if online.time is None:
            obs_t = [t]
        else:
            n = max(1, int(math.ceil((t - online.time) / sense_dt - 1e-9)))
            obs_t = list(online.time + (t - online.time) * np.arange(1, n + 1) / n)
            obs_t[-1] = t
        for to in obs_t:
            online.observe(to, agent.position_at(to) if agent.active(to) else None)
        out.append((None if online.position is None else online.position.copy(), online.belief, online.model))
    return out


def _online_for(sc, human, predictor=None):
    observed = human.model.kind == "rational_irrational" and human.model.nominal == "observed"
    pcfg = sc.predictor
    return reach.OnlinePredictor(human.model.build(), human.model.prior,
                                 predictor or (lambda m: build_predictor(pcfg, m, "frs")), gamma=pcfg.gamma,
                                 horizon=pcfg.horizon, step=pcfg.step, observed_heading=observed, r0=pcfg.r0,
                                 clip_speed=human.model.speed if pcfg.clip_to_reach else None)


@pytest.mark.parametrize("name", list_scenarios())
def test_beliefs_equal_the_old_closed_loop_bookkeeping(name):
    sc = load_scenario(name)
    steps = np.arange(0.0, min(sc.run.duration, 12.0), sc.planner.replan)
    agents = make_agents(sc.humans, sc.world, sc.run.duration + 5.0, sc.run.seed)
    assert sc.humans
    moved = False
    for human, agent in zip(sc.humans, agents):
        old = old_bookkeeping(human, agent, steps, sc.run.sense_dt, sc.predictor.gamma)
        new = drive(_online_for(sc, human), agent, steps, sc.run.sense_dt)
        for (p_old, b_old, m_old), (p_new, b_new, m_new) in zip(old, new):
            assert (p_old is None) == (p_new is None)
            if p_old is not None:
                assert np.allclose(p_old, p_new, atol=1e-12)
            assert np.allclose(b_old, b_new, atol=1e-9)
            assert repr(m_old) == repr(m_new)
            moved |= not np.allclose(b_new, human.model.prior)
    assert moved, f"{name}: no belief ever moved, the comparison tests nothing"


def _same_sets(a, b, tol=1e-6):
    assert np.allclose(a.times, b.times, atol=1e-12)
    for ga, gb in zip(a.sets, b.sets):
        assert shapely.symmetric_difference(ga, gb).area <= tol * max(ga.area, 1e-9)


@pytest.mark.parametrize("kind", ["frs", "bayes"])
def test_occupancies_equal_the_predictor_called_by_hand(kind):
    """eth_replay (observed heading): the old loop rebuilt the predictor for the model around the last heading and
    clipped its sets to the reach disk; OnlinePredictor must give the same sets."""
    from safeplan.simulate import clip_to_reach
    sc = load_scenario("eth_replay")
    pcfg = sc.predictor
    steps = np.arange(0.0, 3.01, 0.5)
    human, agent = next((h, a) for h, a in zip(sc.humans, make_agents(sc.humans, sc.world, 20.0, 0))
                        if all(a.active(t) for t in np.arange(0.0, 3.01, 0.1)))
    old = old_bookkeeping(human, agent, steps, sc.run.sense_dt, pcfg.gamma)
    online = _online_for(sc, human, lambda m: build_predictor(pcfg, m, kind))
    new = drive(online, agent, steps, sc.run.sense_dt)
    assert new[-1][0] is not None and not np.allclose(new[-1][1], human.model.prior)
    occ = online.predict(1.0)
    pos, belief, model = old[-1]
    by_hand = build_predictor(pcfg, model, kind).predict(pos, belief, pcfg.times(steps[-1], 1.0))
    by_hand = clip_to_reach(by_hand, pos, pcfg.r0, human.model.speed)
    assert occ.times[0] == steps[-1]
    _same_sets(occ, by_hand)


def test_batch_observations_equal_one_at_a_time():
    m = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0)
    t = np.arange(8) * 0.4
    rng = np.random.default_rng(1)
    xy = np.cumsum(rng.normal(0.3, 0.2, (8, 2)), axis=0)
    a = reach.OnlinePredictor(m, [0.7, 0.3], reach.ConstantVelocityPredictor(0.2), observed_heading=True)
    b = reach.OnlinePredictor(m, [0.7, 0.3], reach.ConstantVelocityPredictor(0.2), observed_heading=True)
    a.observe(t, xy)
    for ti, pi in zip(t, xy):
        b.observe(ti, pi)
    assert np.array_equal(a.belief, b.belief) and a.heading == b.heading
    # the belief is the tracker's along the headings judged against the previous heading
    tr = reach.BeliefTracker(m, [0.7, 0.3])
    hs = [math.atan2(*(xy[k + 1] - xy[k])[::-1]) for k in range(7)]
    for k in range(1, 7):
        tr.model = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0, nominal_heading=hs[k - 1])
        tr.observe(xy[k], hs[k], 0.4)
    assert np.allclose(a.belief, tr.belief, atol=1e-12)


def test_constant_velocity_prediction_starts_at_the_last_observation():
    m = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0)
    online = reach.OnlinePredictor(m, [0.5, 0.5], reach.ConstantVelocityPredictor(0.1), horizon=2.0, step=0.5)
    online.observe([0.0, 0.4], [[0.0, 0.0], [0.4, 0.2]])
    occ = online.predict()
    assert occ.times[0] == pytest.approx(0.4) and occ.times[-1] == pytest.approx(2.4) and len(occ) == 5
    for t, g in zip(occ.times, occ.sets):
        c = np.array([0.4, 0.2]) + (t - 0.4) * np.array([1.0, 0.5])
        assert g.centroid.distance(shapely.Point(*c)) < 1e-9
        assert g.contains(shapely.Point(c + [0.1, 0.0]).buffer(1e-9).centroid)    # the whole disk is inside
        assert g.area == pytest.approx(math.pi * 0.01, rel=0.01)


def test_margins_grow_each_look_ahead_and_contain_the_disk():
    m = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0)
    margins = [0.0, 0.5, 1.0]
    online = reach.OnlinePredictor(m, [0.5, 0.5], reach.ConstantVelocityPredictor(0.1), horizon=1.0, step=0.5,
                                   margins=margins)
    online.observe(0.0, (0.0, 0.0))
    occ = online.predict()
    for g, q in zip(occ.sets, margins):
        r = 0.1 + q
        assert g.area == pytest.approx(math.pi * r * r, rel=0.01)
        circle = shapely.Point(0, 0).buffer(r, quad_segs=256).exterior
        assert g.buffer(1e-9).contains(circle)          # never smaller than the exact grown disk


def test_errors_are_our_own():
    m = reach.RationalIrrationalHuman(sigma=0.3, speed=1.0)
    online = reach.OnlinePredictor(m, [0.5, 0.5], reach.ConstantVelocityPredictor(0.1))
    with pytest.raises(ObservationError, match="no observation yet"):
        online.predict()
    online.observe(1.0, (0, 0))
    with pytest.raises(ObservationError, match="must increase"):
        online.observe(1.0, (0, 0))
    with pytest.raises(ObservationError, match="two finite"):
        online.observe(2.0, (0, math.nan))
    online.observe(3.0, None)
    with pytest.raises(ObservationError, match="not seen"):
        online.predict()
    with pytest.raises(reach.ReachError, match="infinite"):
        reach.OnlinePredictor(m, [0.5, 0.5], reach.ConstantVelocityPredictor(0.1), horizon=0.4, step=0.4,
                              margins=[0.0, math.inf])
    with pytest.raises(reach.ReachError, match="heads to a goal"):
        g = reach.OnlinePredictor(reach.RationalIrrationalHuman(goal=(1, 1)), [0.5, 0.5],
                                  reach.ConstantVelocityPredictor(0.1), observed_heading=True)
        g.observe([0.0, 0.1, 0.2], [[0, 0], [0.1, 0], [0.2, 0]])
    assert isinstance(ObservationError("x"), ValueError)
