"""safeplan.summary: confidence intervals, grouping, the tables and the figures, on hand-made rows."""
from __future__ import annotations

import json
import math

import pytest

from safeplan.errors import SafeplanError
from safeplan.summary import (BEGIN, END, coverage_by_lookahead, markdown_table, mean_ci, plot_against,
                              recorded_tables, summarize, update_markdown, wilson_ci)


def test_student_t_interval():
    ci = mean_ci([1.0, 2.0, 3.0])
    half = 4.302652729911275 / math.sqrt(3)                   # t_{0.975, 2} s / sqrt(n), s = 1
    assert ci["mean"] == 2.0 and ci["n"] == 3
    assert math.isclose(ci["lo"], 2 - half) and math.isclose(ci["hi"], 2 + half)
    assert mean_ci([5.0]) == {"mean": 5.0, "lo": None, "hi": None, "n": 1}
    assert mean_ci([None, None])["mean"] is None


def test_wilson_interval():
    ci = wilson_ci(3, 3)
    assert ci["mean"] == 1.0 and ci["hi"] == 1.0 and math.isclose(ci["lo"], 0.4385, abs_tol=1e-3)
    ci = wilson_ci(0, 10)
    assert ci["lo"] == 0.0 and math.isclose(ci["hi"], 0.2775, abs_tol=1e-3)
    assert wilson_ci(0, 0)["mean"] is None


def _rows():
    rows = []
    for pred in ("bafrs", "bayes"):
        for delta in (0.1, 0.2):
            for seed in range(3):
                rows.append({"episode_id": f"{pred}{delta}{seed}", "scenario": "s", "predictor": pred,
                             "planner": "nlp", "delta": delta if pred == "bafrs" else None, "seed": seed,
                             "status": "ok", "success": seed > 0, "collision": seed == 0,
                             "contact_speed": 0.0 if seed == 0 else None,
                             "time_to_goal": 10.0 + seed if seed > 0 else None, "min_distance": 0.5 + 0.1 * seed,
                             "planning_time_mean": 0.01, "coverage": 0.9, "conservativeness": 0.3,
                             "coverage_lookahead": json.dumps({"0.25": [9, 10], "0.50": [8, 10]})})
    return rows


def test_groups_and_time_to_goal_over_successes_only():
    groups = summarize(_rows(), ["predictor", "delta"])
    assert [(g["predictor"], g["delta"], g["episodes"]) for g in groups] == [
        ("bafrs", 0.1, 3), ("bafrs", 0.2, 3), ("bayes", None, 6)]
    g = groups[0]
    assert math.isclose(g["success"]["mean"], 2 / 3) and math.isclose(g["collision"]["mean"], 1 / 3)
    assert g["time_to_goal"]["n"] == 2 and g["time_to_goal"]["mean"] == 11.5
    table = markdown_table(groups, ["predictor", "delta"], ("success", "time_to_goal"))
    assert "| bafrs | 0.1 | 3 | 67 % [21, 94] | 11.5 [" in table


def test_coverage_by_lookahead_pools_counts():
    cov = coverage_by_lookahead(_rows())
    assert list(cov) == [0.25, 0.5]
    assert cov[0.25]["mean"] == 0.9 and cov[0.25]["n"] == 120


def test_plot_against_delta(tmp_path):
    path = plot_against(_rows(), "delta", "s", tmp_path / "s_vs_delta.png")
    assert path.stat().st_size > 5000
    assert plot_against(_rows(), "prior", "s", tmp_path / "none.png") is None


def test_recorded_tables():
    rows = [dict(r, scenario=f"biwi_eth#{r['seed']}") for r in _rows()]
    text = recorded_tables(rows)
    assert "**Overall** (3 windows of 1 scenes)" in text
    assert "coverage at +0.25 s" in text and "| bafrs |" in text


def test_update_markdown(tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text(f"intro\n{BEGIN}\nold\n{END}\nrest\n")
    update_markdown(doc, "new ![x](figures/x.png)", figure_prefix="figs/")
    assert doc.read_text() == f"intro\n{BEGIN}\nnew ![x](figs/x.png)\n{END}\nrest\n"
    doc.write_text("no markers")
    with pytest.raises(SafeplanError, match="no .* markers"):
        update_markdown(doc, "x")


def test_episode_ids_stay_text(tmp_path):
    from safeplan.summary.read import read_results
    from safeplan.sweep.results import RESULTS_FILE
    ids = ["0012345678901234", "1306988077555609", "0000000000000e40"]   # 16 hex digits, number-like
    lines = ["episode_id,scenario,seed,status"] + [f"{i},s,0,ok" for i in ids]
    (tmp_path / RESULTS_FILE).write_text("\n".join(lines) + "\n")
    rows = read_results(tmp_path)
    assert [r["episode_id"] for r in rows] == ids and rows[0]["seed"] == 0
