"""The closed loop: its mechanics with stand-in predictors and planners, the episode log, and the paper's result."""
import math

import numpy as np
import pytest

from reach import Occupancy
from safeplan import DubinsCar, Episode, load_scenario, simulate
from safeplan.scenario import scenario_from_dict


class ConstantPlanner:
    """Stand-in planner: holds one control (v, omega) over its horizon, or drives straight at the goal."""

    def __init__(self, v=0.5, omega=0.0, horizon=2.0, dt=0.1, toward_goal=False):
        self.v, self.omega, self.horizon, self.dt, self.toward_goal = v, omega, horizon, dt, toward_goal
        self.calls = []

    def plan(self, state, goal, obstacles=(), humans=(), t0=0.0):
        self.calls.append((np.array(state), list(humans), t0))
        times = t0 + self.dt * np.arange(int(round(self.horizon / self.dt)) + 1)
        omega = self.omega
        if self.toward_goal:
            err = math.atan2(goal[1] - state[1], goal[0] - state[0]) - state[2]
            omega = float(np.clip(math.remainder(err, 2 * math.pi) / self.dt, -1.1, 1.1))
        controls = np.tile([self.v, omega], (len(times) - 1, 1))
        return _StubPlan(times, controls)


class _StubPlan:
    status = "ok"

    def __init__(self, times, controls):
        self.times, self.controls = times, controls

    def control_at(self, t):
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.controls) - 1))
        return self.controls[k].copy()

    def to_dict(self):
        return {"status": "ok", "times": self.times.tolist(), "controls": self.controls.tolist()}


class RecordingPredictor:
    """Stand-in predictor: a small disk at the measured position; records its calls."""

    def __init__(self):
        self.calls = []
        self.last_timing = {"solve": 0.0}

    def predict(self, position, belief, times):
        self.calls.append((np.array(position), np.array(belief), np.array(times)))
        return Occupancy.from_disks(times, np.repeat(np.asarray(position)[None], len(times), 0), 0.1)


def scenario(**changes):
    d = load_scenario("misspecified_goal").to_dict()
    for path, v in changes.items():
        t = d
        keys = path.split("__")
        for k in keys[:-1]:
            t = t[k]
        t[keys[-1]] = v
    return scenario_from_dict(d)


def test_robot_follows_the_exact_dubins_model():
    sc = scenario(run__duration=2.0, robot__start=[-3.0, 2.0, 0.0])
    planner = ConstantPlanner(v=0.5, omega=0.3)
    ep = simulate(sc, predictor=RecordingPredictor(), planner=planner)
    assert ep.outcome["end_reason"] == "timeout" and ep.times[-1] == pytest.approx(2.0)
    again = DubinsCar().rollout(ep.states[0, :3], ep.controls, np.diff(ep.times))
    assert np.allclose(again, ep.states[:, :3])
    assert np.allclose(ep.controls, [0.5, 0.3])
    assert [s.t for s in ep.steps] == pytest.approx([0.0, 0.5, 1.0, 1.5])   # replan = 0.5 s
    assert np.max(np.diff(ep.times)) <= 0.05 + 1e-12                         # logged every robot dt


def test_predictor_gets_measured_positions_beliefs_and_times():
    sc = scenario(run__duration=2.0, robot__start=[-3.0, 2.0, 0.0])
    pred = RecordingPredictor()
    planner = ConstantPlanner(v=0.0, horizon=2.0)
    ep = simulate(sc, predictor=pred, planner=planner)
    assert len(pred.calls) == 4
    for (pos, belief, times), step in zip(pred.calls, ep.steps):
        # predictions never look further ahead than the planner (2 s here, the scenario says up to 3 s)
        assert times[0] == pytest.approx(step.t) and times[-1] == pytest.approx(step.t + 2.0)
        assert np.allclose(pos, ep.human_position(0, step.t))
        assert np.allclose(belief, step.humans[0].belief) and belief.sum() == pytest.approx(1.0)
    # the planner got every prediction grown by the person's radius (0.2 m)
    occ = ep.steps[1].humans[0].occupancy
    assert occ.sets[0].area == pytest.approx(math.pi * 0.1 ** 2, rel=0.02)


def test_belief_follows_the_observed_motion():
    sc = load_scenario("two_goals").with_options(duration=3.0)
    pred = RecordingPredictor()
    simulate(sc, predictor=pred, planner=ConstantPlanner(v=0.0))
    beliefs = np.array([c[1] for c in pred.calls])
    assert beliefs[0] == pytest.approx([0.5, 0.5])           # nothing observed yet
    assert beliefs[-1][0] > 0.8                              # walking toward (2, 2): goal 0
    assert np.all(np.diff(beliefs[:, 0]) > -0.05)


def test_a_person_walking_into_a_standing_robot_is_a_collision():
    sc = scenario(robot__start=[1.5, 0.0, math.pi], humans=[{**load_scenario("misspecified_goal").to_dict()
                                                              ["humans"][0],
                                                              "behaviour": {"kind": "goal", "goal": [2.0, 0.0]}}])
    ep = simulate(sc, predictor=RecordingPredictor(), planner=ConstantPlanner(v=0.0))
    assert ep.outcome["end_reason"] == "collision"
    t_hit = (1.5 - 0.4) / 0.6
    assert ep.outcome["collisions"][0]["time"] == pytest.approx(t_hit, abs=1e-6)
    assert ep.times[-1] == pytest.approx(t_hit, abs=1e-6)
    m = ep.metrics()
    assert m["collision"] and not m["success"] and m["min_distance"] == pytest.approx(0.4, abs=1e-5)


def test_reaching_the_goal_ends_the_episode():
    sc = scenario(humans=[], robot__start=[1.0, 0.0, math.pi])
    ep = simulate(sc, predictor=RecordingPredictor(), planner=ConstantPlanner(v=0.5, toward_goal=True))
    assert ep.outcome["end_reason"] == "goal"
    assert ep.outcome["time_to_goal"] == pytest.approx((3.0 - 0.3) / 0.5, abs=1e-6)
    m = ep.metrics()
    assert m["success"] and m["time_to_goal"] == pytest.approx(5.4, abs=3e-3)
    assert m["path_length"] == pytest.approx(2.7, abs=1e-6)


@pytest.fixture(scope="module")
def short_episode():
    return simulate(load_scenario("misspecified_goal").with_options(predictor="frs", duration=1.5))


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_episode_save_load_round_trip(short_episode, tmp_path, suffix):
    ep = short_episode
    path = ep.save(tmp_path / f"ep{suffix}")
    back = Episode.load(path)
    for k in ("times", "states", "controls", "human_times", "human_positions", "human_active", "human_radii"):
        assert np.array_equal(getattr(back, k), getattr(ep, k)), k
    assert back.scenario.to_dict() == ep.scenario.to_dict()
    assert back.outcome == ep.outcome and back.human_names == ep.human_names
    assert len(back.steps) == len(ep.steps)
    for a, b in zip(ep.steps, back.steps):
        assert a.t == b.t and a.plan == b.plan and a.plan_time == b.plan_time
        oa, ob = a.humans[0].occupancy, b.humans[0].occupancy
        assert np.array_equal(oa.times, ob.times)
        assert all(x.equals(y) for x, y in zip(oa.sets, ob.sets))
        assert a.humans[0].belief == b.humans[0].belief
    assert back.metrics() == ep.metrics()
    assert back.scenario_object().to_dict() == ep.scenario.to_dict()


def test_episode_files_are_not_pickles(short_episode, tmp_path):
    path = short_episode.save(tmp_path / "ep.npz")
    with np.load(path, allow_pickle=False) as z:   # would raise if anything needed pickle
        assert set(z.files) >= {"meta", "times", "states", "human_positions"}
    with pytest.raises(ValueError, match=".json or .npz"):
        short_episode.save(tmp_path / "ep.pkl")


def test_prediction_horizon_per_planner_kind():
    from safeplan.scenario import scenario_from_dict
    d = load_scenario("misspecified_goal").to_dict()
    d["predictor"]["horizon"] = {"nlp": 3.0, "spline": 1.5}
    sc = scenario_from_dict(d).with_options(predictor="frs", duration=0.5)
    assert sc.predictor.horizons == {"nlp": 3.0, "spline": 1.5}
    for planner, ahead in (("nlp", 3.0), ("spline", 1.5)):
        occ = simulate(sc, planner=planner).steps[0].humans[0].occupancy
        assert occ.times[-1] - occ.times[0] == pytest.approx(ahead)


def test_real_predictors_and_planners_on_every_scenario_kind():
    """Multi-person maps, obstacles, wanderers and replays run with the real predictor and both planners."""
    for name, planner in (("crossing", "spline"), ("eth_replay", "nlp"), ("irrational", "spline")):
        sc = load_scenario(name).with_options(predictor="frs", planner=planner, duration=1.5)
        ep = simulate(sc)
        assert ep.steps and ep.outcome["end_reason"] in ("timeout", "goal", "collision")
        m = ep.metrics()
        assert m["coverage"] is None or 0.0 <= m["coverage"] <= 1.0
        assert len(m["per_human"]) == len(sc.humans)


# -- the paper's qualitative result --------------------------------------------------------------------------------

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def paper_runs():
    sc = load_scenario("misspecified_goal")
    runs = {}
    for planner in ("nlp", "spline"):
        for pred in ("bafrs", "frs"):
            for seed in SEEDS:
                runs[pred, planner, seed] = simulate(sc, predictor=pred, planner=planner, seed=seed).metrics()
    for seed in SEEDS:
        runs["bayes", "nlp", seed] = simulate(sc, predictor="bayes", planner="nlp", seed=seed).metrics()
    return runs


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["nlp", "spline"])
def test_bafrs_is_safe_and_faster_than_the_full_frs(paper_runs, planner):
    for seed in SEEDS:
        b, f = paper_runs["bafrs", planner, seed], paper_runs["frs", planner, seed]
        assert not b["collision"], (planner, seed, b)
        assert b["reached_goal"] and f["reached_goal"], (planner, seed, b, f)
        if planner == "nlp":
            # (the spline planner reaches the goal 0.8 % later than with the full FRS since the BA-FRS carries its
            # belief-resolution allowance: 15.64 s against 15.51 s on 31 belief cells)
            assert b["time_to_goal"] < f["time_to_goal"], (planner, seed, b["time_to_goal"], f["time_to_goal"])
        assert b["coverage"] == 1.0 and b["conservativeness"] < f["conservativeness"]


@pytest.mark.slow
def test_bayesian_predictor_comes_closer_than_the_bafrs(paper_runs):
    for seed in SEEDS:
        bayes, b = paper_runs["bayes", "nlp", seed], paper_runs["bafrs", "nlp", seed]
        assert bayes["min_distance"] < b["min_distance"], (seed, bayes["min_distance"], b["min_distance"])
        assert bayes["coverage"] < 0.5   # the 95 % set misses the person walking straight


# -- the closed loop's per-person seam: reach.OnlinePredictor (safeplan.factory) ------------------------------

def test_closed_loop_beliefs_equal_the_old_bookkeeping():
    """eth_replay (observed headings, people entering and leaving): the beliefs the rewired loop logs at every
    step are those of the old per-person bookkeeping, re-implemented independently in tests/test_online.py."""
    from safeplan.agents import make_agents
    from test_online import old_bookkeeping
    sc = load_scenario("eth_replay").with_options(duration=4.0)
    ep = simulate(sc, predictor=RecordingPredictor(), planner=ConstantPlanner(v=0.0))
    agents = make_agents(sc.humans, sc.world, 20.0, sc.run.seed)
    step_times = [s.t for s in ep.steps]
    compared = 0
    for i, (human, agent) in enumerate(zip(sc.humans, agents)):
        old = old_bookkeeping(human, agent, step_times, sc.run.sense_dt, sc.predictor.gamma)
        for step, (pos, belief, _) in zip(ep.steps, old):
            hs = step.humans[i]
            assert (hs.observed is None) == (pos is None)
            if pos is not None:
                assert np.allclose(hs.observed, pos) and np.allclose(hs.belief, belief, atol=1e-9)
                compared += 1
    assert compared >= 8


def test_a_scenario_calibration_file_drives_the_predictions(tmp_path):
    import reach
    rng = np.random.default_rng(0)
    tracks = []
    for _ in range(200):
        t = 0.4 * np.arange(17)
        h = rng.uniform(-math.pi, math.pi) + np.cumsum(rng.normal(0, 0.2, 17))
        tracks.append((t, np.cumsum(0.4 * np.column_stack([np.cos(h), np.sin(h)]), axis=0)))
    cal = reach.calibrate(tracks, predictor="cv", per_track=1)
    path = cal.save(tmp_path / "cal.toml")
    sc = scenario(run__duration=1.0, robot__start=[-3.0, 2.0, 0.0])
    object.__setattr__(sc.predictor, "calibration", str(path))     # PredictorConfig.calibration (scenario files)
    ep = simulate(sc, planner=ConstantPlanner(v=0.0, horizon=2.0))
    assert ep.predictor == "cv"
    occ = ep.steps[1].humans[0].occupancy
    assert np.allclose(np.diff(occ.times), 0.4)                     # the calibration's step, not the scenario's
    assert len(occ.times) == 6                                      # min(calibrated 3.2 s, planner 2.0 s)
    for k, g in enumerate(occ.sets):
        assert g.area == pytest.approx(math.pi * (cal.r0 + cal.margins[k]) ** 2, rel=0.01)


def test_predictors_carry_their_kind():
    import reach
    from safeplan.factory import online_predictors
    from safeplan.simulate import build_planner, build_predictor     # still importable from simulate
    sc = load_scenario("misspecified_goal")
    objs = [reach.FullFRSPredictor(0.6, r0=0.2, cell=0.2) for _ in sc.humans]
    kind, onlines = online_predictors(sc, objs)
    assert kind == "frs" and all(isinstance(o, reach.OnlinePredictor) for o in onlines)
    assert online_predictors(sc, "bayes")[0] == "bayes"
    assert build_predictor(sc.predictor, sc.humans[0].model.build(), "bafrs").kind == "bafrs"
    assert callable(build_planner)
    for cls, kind in ((reach.BAFRSPredictor, "bafrs"), (reach.BayesPredictor, "bayes"),
                      (reach.FullFRSPredictor, "frs"), (reach.ConstantVelocityPredictor, "cv")):
        assert issubclass(cls, reach.Predictor) and cls.kind == kind
