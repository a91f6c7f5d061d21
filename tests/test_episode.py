"""Episode logs: saved and read back exactly (JSON and NPZ); a cut, corrupted or foreign file is an EpisodeError
naming the file, never a raw JSONDecodeError, KeyError or zipfile error."""
import json

import numpy as np
import pytest
from shapely.geometry import Point

from reach import Occupancy
from safeplan import Episode, load_scenario
from safeplan.episode_steps import HumanStep, Step
from safeplan.scenario import Scenario
from safeplan.errors import EpisodeError, SafeplanError


def small_episode() -> Episode:
    occ = Occupancy([0.0, 0.5], [Point(0, 0).buffer(0.2), Point(0.1, 0).buffer(0.4)])
    steps = [Step(0.0, [0.0, 0.0, 0.0, 0.0], [HumanStep([1.0, 2.0], [0.5, 0.5], occ, 0.01, {"solve": 0.005})],
                  {"status": "ok"}, 0.02)]
    return Episode(scenario=load_scenario("misspecified_goal"), predictor="bafrs", planner="nlp", seed=3,
                   times=np.array([0.0, 0.1, 0.2]), states=np.arange(12.0).reshape(3, 4) / 7,
                   controls=np.array([[0.5, 0.1], [0.5, -0.1]]), human_names=["h0"], human_radii=np.array([0.2]),
                   human_times=np.array([0.0, 0.2]), human_positions=np.array([[[1.0, 2.0], [1.1, 2.0]]]),
                   human_active=np.array([[True, False]]), steps=steps,
                   outcome={"end_reason": "timeout", "end_time": 0.2})


def test_error_class():
    assert issubclass(EpisodeError, SafeplanError) and issubclass(EpisodeError, ValueError)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_round_trip_is_exact(tmp_path, suffix):
    ep = small_episode()
    back = Episode.load(ep.save(tmp_path / f"e{suffix}"))
    for k in ("times", "states", "controls", "human_radii", "human_times", "human_positions", "human_active"):
        assert np.array_equal(getattr(back, k), getattr(ep, k)), k
    occ, occ2 = ep.steps[0].humans[0].occupancy, back.steps[0].humans[0].occupancy
    assert all(a.equals_exact(b, 0.0) for a, b in zip(occ.sets, occ2.sets))
    assert back.seed == 3 and back.outcome == ep.outcome and back.human_names == ["h0"]


def test_cut_json_names_file_line_and_column(tmp_path):
    p = small_episode().save(tmp_path / "e.json")
    text = p.read_text()
    p.write_text(text[: len(text) // 2])
    with pytest.raises(EpisodeError, match=r"e\.json: not a complete JSON episode \(cut or corrupted at line 1 "
                                           r"column \d+"):
        Episode.load(p)
    p.write_bytes(b"\xff\xfe{}")
    with pytest.raises(EpisodeError, match=r"e\.json: not a complete JSON episode"):
        Episode.load(p)


def test_json_that_is_not_an_episode(tmp_path):
    p = tmp_path / "e.json"
    p.write_text(json.dumps([1, 2, 3]))
    with pytest.raises(EpisodeError, match=r"e\.json: not a safeplan episode"):
        Episode.load(p)
    d = small_episode().to_dict()
    del d["states"], d["outcome"]
    p.write_text(json.dumps(d))
    with pytest.raises(EpisodeError, match=r"e\.json: not a complete safeplan episode: missing outcome, states"):
        Episode.load(p)
    d = small_episode().to_dict()
    d["steps"] = [{"t": 0.0}]
    p.write_text(json.dumps(d))
    with pytest.raises(EpisodeError, match=r"e\.json: a malformed safeplan episode \(missing field 'robot_state'\)"):
        Episode.load(p)


def test_npz_without_meta_or_cut(tmp_path):
    p = tmp_path / "e.npz"
    np.savez(p, times=np.zeros(3))
    with pytest.raises(EpisodeError, match=r"e\.npz: not a safeplan episode: the npz has no 'meta', 'states'"):
        Episode.load(p)
    small_episode().save(p)
    raw = p.read_bytes()
    p.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(EpisodeError, match=r"e\.npz: not a readable npz episode"):
        Episode.load(p)


def test_missing_file_directory_and_suffix(tmp_path):
    with pytest.raises(EpisodeError, match=r"nope\.json: no such episode file"):
        Episode.load(tmp_path / "nope.json")
    (tmp_path / "d.json").mkdir()
    with pytest.raises(EpisodeError, match="is a directory"):
        Episode.load(tmp_path / "d.json")
    with pytest.raises(EpisodeError, match=r"ends in \.json or \.npz"):
        Episode.load(tmp_path / "e.pkl")


def test_episode_with_wkt_occupancies_from_earlier_versions_loads(tmp_path):
    ep = small_episode()
    d = ep.to_dict()
    occ = ep.steps[0].humans[0].occupancy
    d["steps"][0]["humans"][0]["occupancy"] = {"times": occ.times.tolist(), "wkt": [g.wkt for g in occ.sets]}
    p = tmp_path / "old.json"
    p.write_text(json.dumps(d))
    back = Episode.load(p).steps[0].humans[0].occupancy
    assert back.truncated_from is None
    assert all(a.symmetric_difference(b).area < 1e-9 for a, b in zip(back.sets, occ.sets))


def test_episode_with_a_corrupted_occupancy_is_an_episode_error(tmp_path):
    d = small_episode().to_dict()
    d["steps"][0]["humans"][0]["occupancy"]["wkb"][1] = "not hex"
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(EpisodeError, match=r"bad\.json: a malformed safeplan episode \(occupancy 'wkb'\[1\] is not "
                                           r"a valid WKB geometry"):
        Episode.load(p)


def test_truncation_mark_survives_save_and_load(tmp_path):
    ep = small_episode()
    h = ep.steps[0].humans[0]
    h.occupancy = Occupancy(h.occupancy.times, h.occupancy.sets, truncated_from=0.5)
    for suffix in (".json", ".npz"):
        assert Episode.load(ep.save(tmp_path / f"e{suffix}")).steps[0].humans[0].occupancy.truncated_from == 0.5


def test_episode_keeps_the_typed_scenario_and_stores_its_dict(tmp_path):
    ep = small_episode()
    assert isinstance(ep.scenario, Scenario) and ep.name == "misspecified_goal"
    d = ep.to_dict()
    assert d["scenario"] == ep.scenario.to_dict()
    back = Episode.load(ep.save(tmp_path / "e.json"))
    assert isinstance(back.scenario, Scenario) and back.scenario.to_dict() == ep.scenario.to_dict()
    # a dict in the file layout given to the constructor is read into a Scenario
    again = Episode(**{**ep.__dict__, "scenario": ep.scenario.to_dict()})
    assert again.scenario.robot.radius == ep.scenario.robot.radius


def test_episode_with_a_bad_scenario_names_the_file_and_key(tmp_path):
    d = small_episode().to_dict()
    d["scenario"]["robot"]["radius"] = -1.0
    p = tmp_path / "e.json"
    p.write_text(json.dumps(d))
    with pytest.raises(EpisodeError, match=r"e\.json: a malformed safeplan episode \(.*e\.json: scenario: "
                                           r"robot\.radius"):
        Episode.load(p)
    d["scenario"] = "not a table"
    p.write_text(json.dumps(d))
    with pytest.raises(EpisodeError, match=r"scenario: must be a table"):
        Episode.load(p)
