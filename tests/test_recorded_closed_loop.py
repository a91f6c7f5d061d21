"""The recorded closed-loop benchmark (benchmarks/recorded_closed_loop.py) and its shipped sweeps: calibration
kinds read from the file names, a separately run section written into the page without touching the rest, and
the band sweep holding exactly the bafrs and bafrs:band episodes of recorded_exit (same ids, so their rows
pool)."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from safeplan.sweep import SWEEP_DIR, list_sweeps, load_sweep

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("recorded_closed_loop",
                                                  REPO / "benchmarks" / "recorded_closed_loop.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("path, kind", [("calibrations/cv-crowds_zara01.toml", "cv"),
                                        ("calibrations/h3.2/cv-univ.toml", "cv"),
                                        ("calibrations/bafrs-biwi_eth.toml", "bafrs"),
                                        ("calibrations/bafrs-band-univ.toml", "bafrs:band"),
                                        ("calibrations/frs-band-crowds_zara02.toml", "frs:band")])
def test_calibration_kind_from_the_file_name(bench, path, kind):
    assert bench.calibration_kind(path) == kind


def test_with_method_names_kind_horizon_and_test_scene(bench):
    rows = bench.with_method([
        {"scenario": "students003#0", "predictor": "bafrs", "predictor.calibration": "calibrations/bafrs-band-univ.toml"},
        {"scenario": "biwi_eth#0", "predictor": "cv", "predictor.calibration": "calibrations/h3.2/cv-biwi_eth.toml"},
        {"scenario": "crowds_zara02#0", "predictor": "bafrs", "predictor.calibration": "", "predictor.horizon": 3.0},
        {"scenario": "biwi_hotel#1+lead1.5s", "predictor": "bafrs",
         "predictor.calibration": "calibrations/every_group/bayes-biwi_hotel.toml"},
        {"scenario": "biwi_hotel#1", "predictor": "bafrs", "predictor.calibration": "calibrations/nowhere-univ.toml"}])
    assert [(r["predictor"], r["calibration"], r["horizon"], r["scene"], r["lead_in"]) for r in rows] == [
        ("bafrs:band", "LOSO pooled", 1.6, "univ", 0.0), ("cv", "LOSO pooled", 3.2, "biwi_eth", 0.0),
        ("bafrs", "none", 3.0, "crowds_zara02", 0.0), ("bayes", "LOSO every_group", 1.6, "biwi_hotel", 1.5),
        ("nowhere", "LOSO, calibration file not found", 1.6, "biwi_hotel", 0.0)]
    # the band rows sort right after the single-speed BA-FRS, before the uncalibrated ones; pooled before
    # every_group, as recorded before a lead-in
    keys = [("bafrs:band", "LOSO pooled", "1.6", "nlp"), ("bafrs", "none", "1.5", "nlp"),
            ("bafrs", "LOSO pooled", "1.6", "nlp"), ("cv", "LOSO pooled", "1.6", "nlp"),
            ("cv", "LOSO every_group", "1.6", "nlp", "1.5"), ("cv", "LOSO every_group", "1.6", "nlp", "0")]
    assert sorted(keys, key=bench.order_key) == [keys[3], keys[5], keys[4], keys[2], keys[0], keys[1]]


def test_the_calibration_label_is_the_file_coverage_next_to_the_sweep_that_ran(bench, tmp_path):
    """A sweep folder's rows name calibration files relative to the sweep file its manifest names."""
    import json

    import _recorded_rows as rows_mod
    (tmp_path / "cal").mkdir()
    (tmp_path / "cal" / "cv-univ.toml").write_text('predictor = "cv"\ncoverage = "every_group"\n')
    (tmp_path / "cal" / "frs-univ.toml").write_text('predictor = "frs"\n')          # older files: pooled
    (tmp_path / "s.toml").write_text('name = "s"\n')
    run = tmp_path / "run"
    run.mkdir()
    (run / "sweep-manifest.json").write_text(json.dumps({"source": str(tmp_path / "s.toml")}))
    assert rows_mod.calibration_label("cal/cv-univ.toml", str(run)) == "LOSO every_group"
    assert rows_mod.calibration_label("cal/frs-univ.toml", str(run)) == "LOSO pooled"
    assert rows_mod.calibration_label("cal/cv-univ.toml") == "LOSO, calibration file not found"
    assert rows_mod.calibration_label(str(tmp_path / "cal" / "cv-univ.toml")) == "LOSO every_group"
    # the shipped files say what they are
    for f in (REPO / "safeplan" / "sweeps" / "calibrations").rglob("*.toml"):
        want = "LOSO every_group" if "every_group" in f.parts else "LOSO pooled"
        assert rows_mod.calibration_label(str(f)) == want, f


PAGE = ("# recorded_closed_loop\n\n| | |\n|---|---|\n| command | `python x` |\n\n## Closed loop\n\n| a |\n|---|\n"
        "| 1 |\n\n## The calibrations\n\ntext\n\n## What is measured\n\nThe docstring.\n")


def test_a_section_goes_before_what_is_measured_and_the_rest_stays(bench):
    first = bench.section_text("band", [("Targets", "| t |\n|---|\n| yes |")], "python b --add-section band",
                               "2026-12-15 03:50 UTC")
    page = bench.insert_section(PAGE, "band", first)
    head, tail = PAGE.split("## What is measured")
    assert page.startswith(head) and page.endswith("## What is measured" + tail)     # nothing else changed
    assert page.index("### Targets") < page.index("## What is measured")
    assert page.count(bench.SECTION_START.format("band")) == 1
    # written again, the section is replaced, not added twice
    second = bench.section_text("band", [("Targets", "| t |\n|---|\n| no |")], "python b", "2026-12-15 04:00 UTC")
    again = bench.insert_section(page, "band", second)
    assert again.count("## " + bench.SECTIONS["band"][0]) == 1
    assert "| no |" in again and "| yes |" not in again
    assert again.startswith(head) and again.endswith("## What is measured" + tail)
    # a page without the closing section gets it at the end
    short = "# p\n\n## t\n\nx\n"
    assert bench.insert_section(short, "band", first).startswith(short.rstrip("\n") + "\n\n<!-- section band")


def test_every_shipped_sweep_loads():
    names = list_sweeps()
    assert {"recorded_exit", "recorded_exit_band"} <= set(names)
    for name in names:
        assert len(load_sweep(name)) > 0, name


def test_the_band_sweep_is_the_bafrs_and_band_episodes_of_recorded_exit():
    full = load_sweep(SWEEP_DIR / "recorded_exit.toml")
    band = load_sweep(SWEEP_DIR / "recorded_exit_band.toml")
    in_full = {e.episode_id: e for e in full.episodes}
    bafrs_of_full = {e.episode_id for e in full.episodes
                     if Path(str(dict(e.overrides).get("predictor.calibration", ""))).parent.name == "calibrations"
                     and Path(str(dict(e.overrides)["predictor.calibration"])).stem.startswith("bafrs-")}
    assert len(band) == 24 and {e.episode_id for e in band.episodes} == bafrs_of_full
    kinds = [Path(str(dict(e.overrides)["predictor.calibration"])).stem.rsplit("-", 1)[0] for e in band.episodes]
    assert kinds.count("bafrs-band") == 12 and kinds.count("bafrs") == 12
    for e in band.episodes:     # each window with its own scene's calibration, both planners
        assert in_full[e.episode_id].overrides == e.overrides
        scene = Path(str(dict(e.overrides)["predictor.calibration"])).stem.rsplit("-", 1)[1]
        assert scene == {"students001": "univ", "students003": "univ"}.get(e.scenario.split("#")[0],
                                                                          e.scenario.split("#")[0])
    assert {e.planner for e in band.episodes} == {"nlp", "spline"}
    assert len(full) == 60


def test_band_rows_merge_into_the_page_table_in_order(bench):
    head = "| predictor | calibration | horizon | planner | n |\n|---|---|---|---|---|"
    page = (f"# p\n\n## Closed loop\n\nText.\n\n{head}\n| cv | LOSO | 1.6 | nlp | 6 |\n| bafrs | LOSO | 1.6 | nlp | 6 |\n"
            "| bafrs | none | 1.5 | nlp | 6 |\n\n![figure](f.png)\n\n## Targets\n\n| x |\n|---|\n")
    merged = bench.beside_page_rows(page, "Closed loop", head + "\n| bafrs:band | LOSO | 1.6 | nlp | 6 |\n"
                                    "| bafrs | LOSO | 1.6 | nlp | 5 |", mark=" (new)")
    assert [line.split("|")[1].strip() + " " + line.split("|")[2].strip() for line in merged.splitlines()[2:]] == \
        ["cv LOSO", "bafrs LOSO", "bafrs LOSO (new)", "bafrs:band LOSO (new)", "bafrs none"]
    assert "| bafrs | LOSO (new) | 1.6 | nlp | 5 |" in merged and "| bafrs | LOSO | 1.6 | nlp | 6 |" in merged
    assert merged.splitlines()[:2] == head.splitlines()
    # another header (other columns) or no such heading: nothing to merge into
    assert bench.beside_page_rows(page, "Closed loop", "| predictor | n |\n|---|---|\n| x | 1 |") == ""
    assert bench.beside_page_rows(page, "Nope", head + "\n| bafrs:band | LOSO | 1.6 | nlp | 6 |") == ""


HEADER = ("episode_id,scenario,predictor,planner,predictor.calibration,seed,status,end_reason,contact_speed,n_humans,"
          "success,collision,reached_goal,time_to_goal,path_length,min_distance,coverage,error")


def test_add_section_writes_the_band_rows_beside_the_page_rows(bench, tmp_path):
    """End to end on a made-up results folder of two band episodes (ids of recorded_exit_band): the page's own
    text is kept byte for byte, the section holds their counts, and a second run replaces it."""
    band = load_sweep(SWEEP_DIR / "recorded_exit_band.toml").episodes
    nlp = next(e for e in band if e.planner == "nlp" and e.scenario.startswith("biwi_eth"))
    spline = next(e for e in band if e.planner == "spline" and e.scenario.startswith("biwi_hotel"))
    folder = tmp_path / "run"
    folder.mkdir()
    rows = [(f"{nlp.episode_id},{nlp.scenario},bafrs:band,nlp,calibrations/bafrs-band-biwi_eth.toml,0,ok,goal,,6,"
            "True,False,True,8.5,8.2,0.77,0.98,"),
            (f"{spline.episode_id},{spline.scenario},bafrs:band,spline,calibrations/bafrs-band-biwi_hotel.toml,0,ok,"
            "collision,0.0,6,False,True,False,,4.0,0.0,0.97,")]
    (folder / "results.csv").write_text("\n".join([HEADER] + rows) + "\n")
    docs = tmp_path / "docs"
    docs.mkdir()
    head = ("| predictor | calibration | horizon | planner | lead-in (s) | n | success | collision | "
            "collision (robot moving) | min_distance (m) | time_to_goal (s) | path_length (m) | coverage |")
    page = ("# recorded_closed_loop\n\n## Closed loop on the recorded test-scene windows\n\nText.\n\n" + head + "\n"
            + "|---" * 13 + "|\n| bafrs | LOSO pooled | 1.6 | nlp | 0 | 6 | 17 % | 50 % | 17 % | 0.961 | 10.9 | 4.98 | "
            "92 % |\n| bafrs | none | 1.5 | nlp | 0 | 6 | 83 % | 0 % | 0 % | 1.08 | 10.8 | 9.79 | 86 % |\n\n"
            "## What is measured\n\nThe docstring.\n")
    (docs / "recorded_closed_loop.md").write_text(page)
    argv = ["--sweep", "recorded_exit", "--from", str(folder), "--add-section", "band", "--write-docs", str(docs)]
    assert bench.main(argv) == 0
    text = (docs / "recorded_closed_loop.md").read_text()
    before, after = page.split("## What is measured")
    assert text.startswith(before) and text.endswith("## What is measured" + after)
    section = text[len(before):-len("## What is measured" + after)]
    assert "2 of the 60 episodes of `safeplan sweep recorded_exit`" in section
    targets = section[section.index("### Targets"):section.index("### How the episodes ended")]
    assert "| bafrs:band | LOSO pooled | 1.6 | nlp | 0 | 1 | yes (0 %) | yes (0 %) | yes (100 %) |" in targets
    assert "| bafrs:band | LOSO pooled | 1.6 | spline | 0 | 1 | yes (0 %) | **no** (100 %) | **no** (0 %) |" in targets
    ended = section[section.index("### How the episodes ended"):section.index("### Per test scene")]
    assert "| bafrs:band | LOSO pooled | 1.6 | spline | 0 | 0 | 0 | 1 | 0 |" in ended       # a stopped robot's contact
    beside = section[section.index("### Beside"):section.index("### Targets")].splitlines()
    order = [line.split("|")[1].strip() + " " + line.split("|")[2].strip() for line in beside
             if line.startswith("| bafrs")]
    assert order == ["bafrs LOSO pooled", "bafrs:band LOSO pooled, this section", "bafrs:band LOSO pooled, this section",
                     "bafrs none"]
    assert (docs / "figures" / "recorded_closed_loop_band.png").is_file()
    assert bench.main(argv) == 0                                       # again: replaced, not added twice
    again = (docs / "recorded_closed_loop.md").read_text()
    assert again.count(bench.SECTION_START.format("band")) == 1 and again.count("### Beside") == 1
    assert again.startswith(before) and again.endswith("## What is measured" + after)


def test_in_view_time_counts_the_last_stretch_present_and_within_range(bench):
    """A person walking at 1 m/s along y = 0 from x = 9 toward a robot standing at the origin (range 5 m): absent
    until t = 1 s, present after; within the range from x = 5 (t = 4 s), so at t = 6 s in view for 2 s; a gap in
    the track (absent at t = 6.5 s) starts the count again."""
    import types

    import _recorded_episodes as diag
    t = np.arange(0.0, 8.01, 0.5)
    active = t >= 1.0
    positions = np.column_stack([9.0 - t, np.zeros_like(t)])
    ep = types.SimpleNamespace(human_times=t, human_positions=positions[None], human_active=active[None],
                               times=np.array([0.0, 8.0]), states=np.zeros((2, 4)),
                               scenario=types.SimpleNamespace(run=types.SimpleNamespace(sensing_range=5.0)))
    assert diag.in_view_for(ep, 0, 6.0) == pytest.approx(2.0)
    assert diag.in_view_for(ep, 0, 3.0) == 0.0                        # present, but 6 m away
    ep.human_active = (active & (t != 6.5))[None]
    assert diag.in_view_for(ep, 0, 7.5) == pytest.approx(0.5)         # seen again from t = 7 s


def test_targets_without_unseen_contacts_and_before_after_on_the_same_episodes(bench):
    g = {"predictor": "cv", "calibration": "LOSO", "horizon": 1.6, "planner": "nlp", "episodes": 20,
         "success": {"mean": 0.75}, "collision": {"mean": 0.2}, "collision_moving": {"mean": 0.1}}
    table = bench.targets_table([g], {("cv", "LOSO", "1.6", "nlp", "0"): 2})
    row = table.splitlines()[-1]
    # 4 collisions in 20 (20 %): missed; without the 2 with a person in view < 1 s: 2 in 20 (10 %), met
    assert row.endswith("| **no** (10 %) | **no** (20 %) | yes (75 %) | yes (10 %) |")
    was = dict(g, success={"mean": 0.5}, collision={"mean": 0.3}, collision_moving={"mean": 0.2})
    lines = bench.before_after_table([g], [was]).splitlines()
    assert lines[2] == "| cv | LOSO | 1.6 | nlp | 0 | 20 | 10 / 15 | 6 / 4 | 4 / 2 |"
    assert lines[3] == "| **all** | | | | | 20 | 10 / 15 | 6 / 4 | 4 / 2 |"
    assert bench.before_after_table([g], [dict(was, planner="spline")]) == ""


def test_the_lead_in_table_pairs_the_same_window_and_configuration(bench):
    """Rows of two windows run with and without a lead-in (and one window only without): the table counts the
    pairs alone, and the collisions with people in view < 1 s from the ids given."""
    def row(eid, window, lead, success=False, collision=False, speed=0.0, planner="nlp"):
        label = window + (f"+lead{lead:g}s" if lead else "")
        return {"episode_id": eid, "scenario": label, "predictor": "cv", "calibration": "LOSO every_group",
                "horizon": 1.6, "planner": planner, "lead_in": lead, "status": "ok", "success": success,
                "collision": collision, "contact_speed": speed}
    rows = [row("a0", "biwi_eth#1", 0.0, collision=True, speed=0.8), row("a1", "biwi_eth#1", 1.5, success=True),
            row("b0", "biwi_hotel#2", 0.0, collision=True, speed=0.0), row("b1", "biwi_hotel#2", 1.5, collision=True,
                                                                           speed=0.5),
            row("c0", "crowds_zara01#0", 0.0, success=True),                # no lead-in run: not paired
            row("d1", "biwi_eth#1", 1.5, planner="spline")]                   # no plain run: not paired
    lines = bench.lead_in_table(rows, {"a0", "b1"}).splitlines()
    assert lines[2] == "| cv | LOSO every_group | 1.6 | nlp | 1.5 | 2 | 0 / 1 | 2 / 1 | 1 / 1 | 1 / 1 |"
    assert lines[3] == "| **all** | | | | | 2 | 0 / 1 | 2 / 1 | 1 / 1 | 1 / 1 |"
    assert len(lines) == 4
    assert bench.lead_in_table([r for r in rows if r["lead_in"] == 0], set()) == ""
