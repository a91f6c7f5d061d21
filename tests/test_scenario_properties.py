"""Property-based: scenario files written from random valid values pass `check` (and read back the values
written); with one value made invalid, `check` raises a ScenarioError naming the file and that key, never
another exception."""
import json
import math

import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from safeplan import ScenarioError
from safeplan.scenario import check_scenario

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


# -- a small TOML writer for the test's dicts ------------------------------------------------------------------

def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(v)


def _is_tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def to_toml(d: dict, prefix: str = "") -> str:
    out = [f"{k} = {_value(v)}" for k, v in d.items() if not isinstance(v, dict) and not _is_tables(v)]
    for k, v in d.items():
        if isinstance(v, dict):
            out += [f"[{prefix}{k}]", to_toml(v, f"{prefix}{k}.")]
        elif _is_tables(v):
            for item in v:
                out += [f"[[{prefix}{k}]]", to_toml(item, f"{prefix}{k}.")]
    return "\n".join(out)


# -- random valid scenarios ---------------------------------------------------------------------------------------

def _inside(draw, b, margin=0.6):
    return [draw(st.floats(b[0] + margin, b[2] - margin)), draw(st.floats(b[1] + margin, b[3] - margin))]


@st.composite
def scenarios(draw):
    x0, y0 = draw(st.floats(-10, 0)), draw(st.floats(-10, 0))
    b = [x0, y0, x0 + draw(st.floats(4, 15)), y0 + draw(st.floats(4, 15))]
    v_max = draw(st.floats(0.2, 2.0))
    humans = []
    for i in range(draw(st.integers(1, 2))):
        p = draw(st.floats(0.05, 0.95))
        if draw(st.booleans()):
            first, second = _inside(draw, b), _inside(draw, b)
            # two goals closer than the model's at-goal tolerance are one hypothesis twice (refused by the model)
            assume(math.hypot(first[0] - second[0], first[1] - second[1]) > 0.01)
            model = {"kind": "goal_directed", "goals": [first, second],
                     "sigma": draw(st.floats(0.05, 1.5)), "prior": [p, 1 - p]}
        else:
            model = {"kind": "rational_irrational", "sigma": draw(st.floats(0.05, 1.5)),
                     "nominal_heading": draw(st.floats(-3.1, 3.1)), "prior": [p, 1 - p]}
        humans.append({"name": f"p{i}", "speed": draw(st.floats(0.1, 2.0)), "radius": draw(st.floats(0, 0.4)),
                       "start": _inside(draw, b),
                       "behaviour": {"kind": "goal", "goal": _inside(draw, b),
                                     "heading_noise": draw(st.floats(0, 0.5))},
                       "model": model})
    r0 = draw(st.floats(0.15, 0.5))
    horizon = draw(st.floats(0.5, 3.0))
    dt = draw(st.sampled_from([0.05, 0.1, 0.2]))
    p_horizon = draw(st.integers(int(math.ceil(0.5 / dt)), int(4.0 / dt))) * dt   # a multiple of dt
    return {
        "name": "random", "description": "random valid values",
        "world": {"bounds": b, "enclosed": draw(st.booleans())},
        "robot": {"start": _inside(draw, b) + [draw(st.floats(-3.1, 3.1))], "goal": _inside(draw, b),
                  "v_max": v_max, "speed": draw(st.floats(0, 1)) * v_max, "radius": draw(st.floats(0, 0.3)),
                  "omega_max": draw(st.floats(0.2, 2.0)), "goal_tolerance": draw(st.floats(0.1, 0.5))},
        "humans": humans,
        "predictor": {"kind": draw(st.sampled_from(["bafrs", "bayes", "frs"])), "horizon": horizon,
                      "step": draw(st.floats(0.05, 1)) * horizon, "gamma": draw(st.floats(0, 3)), "r0": r0,
                      "bafrs": {"delta": draw(st.floats(0, 0.15)), "cell": draw(st.floats(0.1, 1.4)) * r0,
                                "belief_cells": draw(st.integers(5, 41))},
                      "bayes": {"mass": draw(st.floats(0.5, 0.99)), "cell": draw(st.floats(0.02, 0.1))},
                      "frs": {"cell": draw(st.floats(0.1, 1.4)) * r0}},
        "planner": {"kind": draw(st.sampled_from(["nlp", "spline"])), "dt": dt, "horizon": p_horizon,
                    "replan": draw(st.floats(0.1, 1.0)) * p_horizon},
        "run": {"duration": draw(st.floats(0.5, 30)), "seed": draw(st.integers(0, 2**31)),
                "sense_dt": draw(st.floats(0.05, 0.5)), "personal_space": draw(st.floats(0, 1.5))},
    }


def _write(tmp_path, data):
    p = tmp_path / "random.toml"
    p.write_text(to_toml(data))
    return p


@settings(max_examples=12, **SETTINGS)
@given(data=scenarios())
def test_random_valid_scenarios_pass_check_and_keep_their_values(tmp_path, data):
    sc = check_scenario(_write(tmp_path, data))
    assert sc.robot.v_max == data["robot"]["v_max"] and sc.robot.start == tuple(data["robot"]["start"])
    assert [h.speed for h in sc.humans] == [h["speed"] for h in data["humans"]]
    assert sc.predictor.kwargs("bafrs") == data["predictor"]["bafrs"]
    assert sc.planner.replan == data["planner"]["replan"] and sc.run.seed == data["run"]["seed"]


# -- one value made invalid ---------------------------------------------------------------------------------------

_TEXT = st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=8)   # what a TOML string can hold
_not_a_number = st.one_of(_TEXT, st.booleans(), st.lists(st.integers(), max_size=2))
_non_positive = st.one_of(st.floats(max_value=0.0, allow_nan=False), st.just(math.nan), st.just(-math.inf))

#: (dotted key, where it is set, invalid values). Index 0 of humans.
INVALID = [
    ("robot.v_max", ["robot", "v_max"], st.one_of(_non_positive, _not_a_number)),
    ("robot.start", ["robot", "start"], st.one_of(st.lists(st.floats(-1, 1), max_size=2), _TEXT)),
    ("robot.goal", ["robot", "goal"], st.just("far")),
    ("world.bounds", ["world", "bounds"], st.just([1.0, 1.0, 0.0, 2.0])),
    ("humans[0].speed", ["humans", 0, "speed"], _non_positive),
    ("humans[0].model.prior", ["humans", 0, "model", "prior"],
     st.floats(0.51, 5).map(lambda p: [p, p])),
    ("humans[0].behaviour.kind", ["humans", 0, "behaviour", "kind"],
     _TEXT.filter(lambda s: s not in ("goal", "waypoints", "wander", "stand", "replay"))),
    ("run.duration", ["run", "duration"], _non_positive),
    ("run.seed", ["run", "seed"], st.one_of(st.integers(max_value=-1), st.floats(0.5, 10))),
    ("predictor.step", ["predictor", "step"], st.floats(3.01, 100)),
    ("predictor.r0", ["predictor", "r0"], st.one_of(_non_positive, st.floats(1e-4, 0.05))),
    ("predictor.bafrs.delta", ["predictor", "bafrs", "delta"], st.floats(-10, -1e-6)),
    ("predictor.bafrs.cell", ["predictor", "bafrs", "cell"], st.floats(-1, 0)),
    ("predictor.bafrs.belief_cells", ["predictor", "bafrs", "belief_cells"], st.integers(-3, 4)),
    ("predictor.bafrs.belief_cell", ["predictor", "bafrs", "belief_cell"], st.integers(5, 30)),
    ("predictor.bayes.mass", ["predictor", "bayes", "mass"],
     st.one_of(st.floats(1.0, 10), st.floats(-1, 0))),
    ("predictor.frs.cell", ["predictor", "frs", "cell"], _not_a_number),
    ("planner.replan", ["planner", "replan"], st.floats(4.01, 50)),
    ("planner.horizon", ["planner", "horizon"], st.floats(0.0, 0.25)),
    ("planner.dt", ["planner", "dt"], st.one_of(_non_positive, _not_a_number)),
    ("planner.nlp.n_control_points", ["planner", "nlp", "n_control_points"], st.integers(-2, 4)),
    ("plannr", ["plannr"], st.just(1)),
]


def _set(data, path, value):
    node = data
    for step in path[:-1]:
        if isinstance(node, dict) and step not in node:
            node[step] = {}
        node = node[step]
    node[path[-1]] = value


@settings(max_examples=60, **SETTINGS)
@given(data=scenarios(), case=st.sampled_from(INVALID), choice=st.data())
def test_random_invalid_value_names_its_key(tmp_path, data, case, choice):
    key, path, values = case
    value = choice.draw(values)
    if key == "robot.goal":
        b = data["world"]["bounds"]
        value = [b[2] + 1.0, b[3] + 1.0]
    if key == "predictor.r0" and value > 0:   # below half the diagonal of the BA-FRS cell: no grid node inside
        value = min(value, 0.9 * data["predictor"]["bafrs"]["cell"] * math.sqrt(2.0) / 2.0)
    if key == "planner.horizon" and value > 0:
        data["planner"]["replan"] = value         # so that only the horizon is wrong
    _set(data, path, value)
    p = _write(tmp_path, data)
    with pytest.raises(ScenarioError) as exc:
        check_scenario(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}: {key}"), (msg, key, value)
