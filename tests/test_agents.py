"""Simulated and recorded people: each behaviour against what it should do, by hand."""
import math

import numpy as np
import pytest
from shapely.geometry import Point, box

from safeplan.agents import Agent, make_agent, make_agents, observed_heading
from safeplan.scenario import BehaviourConfig, HumanConfig, ModelConfig, Obstacle, World, load_scenario

WORLD = World((-4.0, -3.0, 4.0, 3.0))
MODEL = ModelConfig("goal_directed", (0.5, 0.5), 0.6, goals=((2.0, 2.0), (2.0, -2.0)))


def human(behaviour, start=(0.0, 0.0), speed=0.6, radius=0.2):
    return HumanConfig("h", start, speed, radius, behaviour, MODEL)


def test_goal_walker_without_noise_arrives_on_time_and_stands():
    a = make_agent(human(BehaviourConfig("goal", goal=(2.0, 0.0))), WORLD, 10.0, np.random.default_rng(0))
    t = np.array([0.0, 1.0, 2.0, 10 / 3, 5.0, 9.0])
    expected = np.column_stack([np.minimum(0.6 * t, 2.0), np.zeros_like(t)])
    assert np.allclose(a.position_at(t), expected, atol=1e-9)
    assert np.allclose(a.position_at(-3.0), [0.0, 0.0])  # stands at its start before t = 0
    assert a.active(np.array([-1.0, 0.0, 20.0])).all()


def test_goal_walker_noise_is_seeded_and_still_arrives():
    b = BehaviourConfig("goal", goal=(2.0, 0.0), heading_noise=0.3, noise_dt=0.1)
    a1 = make_agent(human(b), WORLD, 10.0, np.random.default_rng(1))
    a2 = make_agent(human(b), WORLD, 10.0, np.random.default_rng(1))
    a3 = make_agent(human(b), WORLD, 10.0, np.random.default_rng(2))
    t = np.linspace(0, 3, 31)
    assert np.array_equal(a1.position_at(t), a2.position_at(t))
    assert not np.allclose(a1.position_at(t), a3.position_at(t))
    assert np.allclose(a1.position_at(9.0), [2.0, 0.0])
    # it walks at its speed
    steps = np.hypot(*np.diff(a1.position_at(np.linspace(0, 2, 41)), axis=0).T)
    assert np.all(steps <= 0.6 * 0.05 + 1e-9)


def test_waypoints_at_constant_speed():
    b = BehaviourConfig("waypoints", waypoints=((1.0, 0.0), (1.0, 1.0)))
    a = make_agent(human(b, speed=0.5), WORLD, 10.0, np.random.default_rng(0))
    assert np.allclose(a.position_at(np.array([1.0, 2.0, 3.0, 4.0, 8.0])),
                       [[0.5, 0], [1, 0], [1, 0.5], [1, 1], [1, 1]])
    loop = make_agent(human(BehaviourConfig("waypoints", waypoints=((1.0, 0.0),), loop=True), speed=0.5), WORLD,
                      10.0, np.random.default_rng(0))
    assert np.allclose(loop.position_at(np.array([2.0, 3.0, 4.0, 5.0])), [[1, 0], [0.5, 0], [0, 0], [0.5, 0]])


def test_wanderer_stays_inside_and_out_of_obstacles():
    world = World((-2.0, -2.0, 2.0, 2.0), (Obstacle("block", box(0.5, -0.5, 1.5, 0.5)),))
    b = BehaviourConfig("wander", turn_noise=2.0, noise_dt=0.1)
    a = make_agent(human(b, start=(-1.0, 0.0), radius=0.2), world, 60.0, np.random.default_rng(3))
    p = a.position_at(np.linspace(0, 60, 1201))
    assert np.all(np.abs(p) <= 2.0 - 0.2 + 1e-9)
    blocked = box(0.5, -0.5, 1.5, 0.5).buffer(0.2)
    assert not any(blocked.contains(Point(q)) for q in p)
    assert np.ptp(p[:, 0]) > 1.0  # it does move around


def test_stand():
    a = make_agent(human(BehaviourConfig("stand"), start=(1.0, -1.0)), WORLD, 5.0, np.random.default_rng(0))
    assert np.allclose(a.position_at(np.array([0.0, 2.5, 7.0])), [[1, -1]] * 3)


def test_replay_interpolates_and_comes_and_goes():
    b = BehaviourConfig("replay", track_times=(1.0, 1.4, 1.8), track_positions=((0.0, 0.0), (0.4, 0.0), (0.4, 0.8)))
    a = make_agent(human(b, start=(0.0, 0.0)), WORLD, 5.0, np.random.default_rng(0))
    assert np.allclose(a.position_at(np.array([1.2, 1.6])), [[0.2, 0.0], [0.4, 0.4]])
    assert list(a.active(np.array([0.9, 1.0, 1.5, 1.8, 1.9]))) == [False, True, True, True, False]


def test_shipped_replay_matches_the_recording():
    sc = load_scenario("eth_replay")
    agents = make_agents(sc.humans, sc.world, 25.0, 0)
    rows = np.loadtxt(sc.source.replace("eth_replay.toml", "data/biwi_eth_excerpt.txt"))
    mine = rows[rows[:, 1] == 35]
    t = (mine[:, 0] - 1630) / 15.0            # 10 frame ids = 0.667 s in biwi_eth
    assert np.allclose(agents[2].position_at(t), mine[:, 2:4] - [7.0, 5.5])
    speed = np.hypot(*np.diff(mine[:, 2:4], axis=0).T) / np.diff(t)
    assert 0.8 < np.median(speed) < 2.0       # a plausible walking speed only with the 0.667 s step


def test_agent_validation_and_heading():
    with pytest.raises(ValueError):
        Agent("x", 0.2, [0.0, 0.0], [[0, 0], [1, 0]])
    assert observed_heading((0, 0), (0, 1)) == pytest.approx(math.pi / 2)
    assert observed_heading((0, 0), (0.001, 0)) is None
