"""safeplan.config: the shared reader of TOML tables (typed keys, ranges, did-you-mean) and dotted keys."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from safeplan.config import ConfigError, Table, get_key, parse_key, read_toml, render_key, set_key
from safeplan.errors import SafeplanError, ScenarioError


def test_scenario_error_is_a_config_error():
    assert issubclass(ScenarioError, ConfigError) and issubclass(ConfigError, SafeplanError)
    assert issubclass(ConfigError, ValueError)


def test_take_converts_and_checks_ranges():
    t = Table({"a": 2, "b": 0.5, "c": [1, 2], "d": "x", "e": True}, "f.toml", "sec")
    assert t.take("a", "float") == 2.0 and isinstance(t.take("b", "float"), float)
    assert t.take("c", "vec2") == (1.0, 2.0)
    assert t.take("d", "str", choices=("x", "y")) == "x"
    assert t.take("e", "bool") is True
    assert t.take("missing", "float", 7.0) == 7.0
    t.done()
    with pytest.raises(ConfigError, match=r"^f\.toml: sec\.a: must lie in \(0, 1\), got 2$"):
        Table({"a": 2}, "f.toml", "sec").take("a", "float", check=lambda v: 0 < v < 1, problem="must lie in (0, 1)")
    with pytest.raises(ConfigError, match=r"f\.toml: sec\.a: missing \(required\)"):
        Table({}, "f.toml", "sec").take("a", "float")


@pytest.mark.parametrize("kind, value", [("float", math.nan), ("float", math.inf), ("float", "1"), ("float", True),
                                         ("int", 1.5), ("int", False), ("bool", 1), ("str", 3),
                                         ("vec3", [1, 2]), ("vec2", [1, math.nan]), ("floats", []),
                                         ("points", [[1, 2], [3]]), ("float_or_inf", math.nan)])
def test_take_refuses_wrong_kinds(kind, value):
    with pytest.raises(ConfigError, match=r"^src: t\.k: must be"):
        Table({"k": value}, "src", "t").take("k", kind)


def test_take_accepts_infinity_only_where_allowed():
    assert Table({"k": math.inf}, "src", "t").take("k", "float_or_inf") == math.inf


def test_unknown_key_and_unknown_choice_suggest_the_closest():
    t = Table({"belief_cell": 3}, "f.toml", "predictor.bafrs")
    t.take("belief_cells", "int", 21)
    with pytest.raises(ConfigError, match=r"predictor\.bafrs\.belief_cell: unknown key; did you mean 'belief_cells'\?"):
        t.done()
    with pytest.raises(ConfigError, match=r"kind: 'bafr' is not one of 'bafrs', 'bayes'; did you mean 'bafrs'\?"):
        Table({"kind": "bafr"}, "f.toml").take("kind", "str", choices=("bafrs", "bayes"))


def test_the_error_class_is_the_callers():
    with pytest.raises(ScenarioError):
        Table({"x": 1}, "s.toml", "", ScenarioError).done()
    with pytest.raises(ScenarioError, match="must be a table"):
        Table({"sub": 3}, "s.toml", "", ScenarioError).table("sub")
    with pytest.raises(ScenarioError, match=r"humans: must be an array of tables"):
        Table({"humans": 3}, "s.toml", "", ScenarioError).tables("humans")


def test_read_toml_names_file_and_line(tmp_path):
    good = tmp_path / "a.toml"
    good.write_text('x = 1\n[t]\ny = "é"\n', encoding="utf-8")
    assert read_toml(good) == {"x": 1, "t": {"y": "é"}}
    bad = tmp_path / "b.toml"
    bad.write_bytes(b'x = 1\ny = 2\nname = "caf\xe9"\n')     # Latin-1, not UTF-8
    with pytest.raises(ConfigError, match=r"b\.toml: line 3: not valid UTF-8"):
        read_toml(bad)
    with pytest.raises(ScenarioError, match=r"is a directory, not a scenario file"):
        read_toml(tmp_path, ScenarioError, "scenario")
    with pytest.raises(ConfigError, match=r"nope\.toml: cannot be read"):
        read_toml(tmp_path / "nope.toml")
    syntax = tmp_path / "c.toml"
    syntax.write_text("[t\n")
    with pytest.raises(ConfigError, match=r"c\.toml: not valid TOML: .*line 1"):
        read_toml(syntax)


def test_dotted_keys():
    assert parse_key("humans[0].model.prior") == ["humans", 0, "model", "prior"]
    assert parse_key("humans.0.model.prior") == ["humans", 0, "model", "prior"]
    assert render_key(parse_key("humans.*.speed")) == "humans[*].speed"
    d = {"humans": [{"speed": 1.0}, {"speed": 2.0}]}
    set_key(d, parse_key("humans[*].speed"), 3.0)
    assert [h["speed"] for h in d["humans"]] == [3.0, 3.0]
    set_key(d, parse_key("predictor.bafrs.delta"), 0.1)
    assert get_key(d, parse_key("predictor.bafrs.delta")) == 0.1 and get_key(d, ["nothing"], "dflt") == "dflt"
    with pytest.raises(ValueError, match="out of range"):
        set_key(d, parse_key("humans[5].speed"), 1.0)
    with pytest.raises(ValueError):
        parse_key("0.humans")


_NAME = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,6}", fullmatch=True)


@settings(max_examples=200)
@given(st.lists(st.one_of(_NAME, st.integers(0, 99)), min_size=1, max_size=6).filter(lambda p: isinstance(p[0], str)))
def test_dotted_keys_render_and_parse_back(path):
    assert parse_key(render_key(path)) == path
