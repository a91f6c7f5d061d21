"""Rows of the recorded closed-loop sweeps (benchmarks/recorded_closed_loop.py): read from sweep folders, labelled
with the predictor kind, calibration, horizon and test scene, and ordered for the tables."""
from __future__ import annotations

from pathlib import Path

from safeplan.summary import read_results

CAL_COLUMN = "predictor.calibration"
TEST_SCENE = {"biwi_eth": "biwi_eth", "biwi_hotel": "biwi_hotel", "students001": "univ", "students003": "univ",
              "crowds_zara01": "crowds_zara01", "crowds_zara02": "crowds_zara02"}


def with_method(rows) -> list:
    """Rows with 'calibration' ('LOSO' or 'none'), 'horizon' (the prediction horizon, s) and 'scene' (the test
    scene of the window) added; a calibrated row's 'predictor' is its calibration's kind (the file's name
    `<kind>-<scene>.toml`; the sweep's table gives the scenario's kind there)."""
    out = []
    for r in rows:
        scene = TEST_SCENE.get(str(r["scenario"]).split("#")[0], str(r["scenario"]).split("#")[0])
        cal = r.get(CAL_COLUMN)
        if cal:
            kind = calibration_kind(cal)
            horizon = 3.2 if "h3.2" in Path(cal).parts else 1.6
            out.append(dict(r, predictor=kind, calibration="LOSO", horizon=horizon, scene=scene))
        else:
            out.append(dict(r, calibration="none", horizon=float(r.get("predictor.horizon") or 1.5), scene=scene))
    return out


def calibration_kind(path) -> str:
    """The predictor kind of a calibration file named `<kind>-<test scene>.toml`, where a kind's ':' is written
    '-' (calibrations/bafrs-band-univ.toml: 'bafrs:band'; test scenes have no '-')."""
    return Path(path).stem.rsplit("-", 1)[0].replace("-", ":")


def key_of(r) -> tuple:
    return (r["predictor"], r["calibration"], f"{r['horizon']:g}", r["planner"])


def order(g) -> tuple:
    kinds = ["cv", "frs", "bafrs", "bafrs:band", "bayes"]
    return (g.get("calibration") != "LOSO", kinds.index(g["predictor"]) if g["predictor"] in kinds else 9,
            float(g.get("horizon") or 0), g.get("planner"), g.get("scene", ""))


def order_key(k: tuple) -> tuple:
    return order({"predictor": k[0], "calibration": k[1], "horizon": k[2], "planner": k[3]})


def _raw_ids(folder: Path) -> list:
    """{id as `read_results` types it: id as written (16 hex digits)} for FOLDER/results.csv."""
    import csv
    out = {}
    with open(Path(folder) / "results.csv", newline="") as f:
        for row in csv.DictReader(f):
            raw = row["episode_id"]
            out[raw] = raw
            if raw.isdigit():
                out[int(raw)] = raw
    return out


def read_rows(folders) -> list:
    """The rows of the sweep folders, pooled (an episode id once), with `with_method`'s columns and '_folder'."""
    rows, seen = [], set()
    for folder in folders:
        ids = _raw_ids(folder)                 # read_results types an all-digit id as a number
        for r in read_results(folder):
            eid = ids.get(r["episode_id"], str(r["episode_id"]))
            if eid not in seen:
                seen.add(eid)
                rows.append(dict(r, episode_id=eid, _folder=str(folder)))
    return with_method(rows)
