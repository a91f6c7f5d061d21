"""Rows of the recorded closed-loop sweeps (benchmarks/recorded_closed_loop.py): read from sweep folders, labelled
with the predictor kind, calibration, horizon and test scene, and ordered for the tables."""
from __future__ import annotations

import functools
import json
from pathlib import Path

from _common import REPO

from safeplan.summary import read_results

CAL_COLUMN = "predictor.calibration"
TEST_SCENE = {"biwi_eth": "biwi_eth", "biwi_hotel": "biwi_hotel", "students001": "univ", "students003": "univ",
              "crowds_zara01": "crowds_zara01", "crowds_zara02": "crowds_zara02"}


#: The sweep files' folder: a calibration path of a row is relative to the sweep file that named it.
SWEEPS = REPO / "safeplan" / "sweeps"
LEAD_IN_MARK = "+lead"
#: the calibration labels in table order (others after them)
CALIBRATIONS = ("LOSO pooled", "LOSO every_group")


def with_method(rows) -> list:
    """Rows with 'calibration' ('LOSO pooled' or 'LOSO every_group', from the calibration file's `coverage`; 'none'
    for an uncalibrated row), 'horizon' (the prediction horizon, s), 'lead_in' (s, from the window's label:
    `window_scenarios`'s lead-in, 0 without) and 'scene' (the test scene of the window) added; a calibrated
    row's 'predictor' is its calibration's kind (the file's name `<kind>-<scene>.toml`; the sweep's table gives
    the scenario's kind there)."""
    out = []
    for r in rows:
        label = str(r["scenario"])
        scene = TEST_SCENE.get(label.split("#")[0], label.split("#")[0])
        extra = {"scene": scene, "lead_in": window_lead_in(label)}
        cal = r.get(CAL_COLUMN)
        if cal:
            kind = calibration_kind(cal)
            horizon = 3.2 if "h3.2" in Path(cal).parts else 1.6
            out.append(dict(r, predictor=kind, calibration=calibration_label(cal, r.get("_folder")),
                            horizon=horizon, **extra))
        else:
            out.append(dict(r, calibration="none", horizon=float(r.get("predictor.horizon") or 1.5), **extra))
    return out


def window_lead_in(label: str) -> float:
    """The lead-in (s) of a window from its label ('biwi_eth#0+lead1.5s': 1.5; 'biwi_eth#0': 0)."""
    if LEAD_IN_MARK not in label:
        return 0.0
    return float(label.split(LEAD_IN_MARK, 1)[1].rstrip("s"))


def window_base(label: str) -> str:
    """A window's label without its lead-in ('biwi_eth#0+lead1.5s': 'biwi_eth#0')."""
    return label.split(LEAD_IN_MARK, 1)[0]


@functools.cache
def _sweep_dir(folder: str | None) -> Path:
    """The folder of the sweep file that a sweep folder ran (its manifest's `source`), else safeplan/sweeps."""
    if folder:
        try:
            source = json.loads((Path(folder) / "sweep-manifest.json").read_text()).get("source")
            if source and Path(source).is_file():
                return Path(source).resolve().parent
        except (OSError, ValueError):
            pass
    return SWEEPS


@functools.cache
def _coverage(path: str) -> str | None:
    import tomllib
    try:
        with open(path, "rb") as f:
            return str(tomllib.load(f).get("coverage", "pooled"))
    except (OSError, ValueError):
        return None


def calibration_label(cal: str, folder: str | None = None) -> str:
    """'LOSO pooled' or 'LOSO every_group': the `coverage` of the calibration file `cal` (relative to the sweep
    file of the sweep folder `folder`, else to safeplan/sweeps; a file without `coverage` was written before
    every_group existed: pooled); 'LOSO, calibration file not found' when it cannot be read."""
    p = Path(cal)
    for candidate in ([p] if p.is_absolute() else [_sweep_dir(folder) / p, SWEEPS / p]):
        coverage = _coverage(str(candidate))
        if coverage is not None:
            return f"LOSO {coverage}"
    return "LOSO, calibration file not found"


def calibration_kind(path) -> str:
    """The predictor kind of a calibration file named `<kind>-<test scene>.toml`, where a kind's ':' is written
    '-' (calibrations/bafrs-band-univ.toml: 'bafrs:band'; test scenes have no '-')."""
    return Path(path).stem.rsplit("-", 1)[0].replace("-", ":")


def key_of(r) -> tuple:
    """A group's key: (predictor, calibration, horizon, planner, lead-in) as the tables write them."""
    return (r["predictor"], r["calibration"], f"{float(r['horizon']):g}", r["planner"],
            f"{float(r.get('lead_in') or 0.0):g}")


def order(g) -> tuple:
    kinds = ["cv", "frs", "bafrs", "bafrs:band", "bayes"]
    cal = str(g.get("calibration") or "")
    return (not cal.startswith("LOSO"), kinds.index(g["predictor"]) if g["predictor"] in kinds else 9,
            float(g.get("horizon") or 0), CALIBRATIONS.index(cal) if cal in CALIBRATIONS else len(CALIBRATIONS), cal,
            float(g.get("lead_in") or 0.0), g.get("planner"), g.get("scene", ""))


def order_key(k: tuple) -> tuple:
    """`order` of a key (predictor, calibration, horizon, planner[, lead-in])."""
    return order({"predictor": k[0], "calibration": k[1], "horizon": k[2], "planner": k[3],
                  "lead_in": k[4] if len(k) > 4 else 0.0})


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
