"""Where the area of the speed-band BA-FRS goes, on one leave-one-scene-out fold (ETH/UCY).

For the test samples of one scene, with the band calibration of that fold (from the `--json` file of
`python -m safeplan.evaluation --predictors bafrs:band ... --json FILE`): the uncalibrated set at the last
look-ahead, split by whether the person kept to the δ-likely cone of the last heading (the rational branch) or
turned out of it, and the same sets with the belief frozen (gamma = 0: no drift toward "irrational" within the
horizon). Prints a Markdown table; CPU seconds, not wall time.

    python benchmarks/study_speed_band.py --json docs/results/prediction.json --test crowds_zara01 --max-test 100
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import reach
from reach.conformal import make_samples, subsample
from reach.online import observed_heading
from safeplan.evaluation import scene_files, scene_tracks


def _cone_half_width(cal: reach.Calibration, delta: float) -> float:
    """Half-width (rad) of the δ-likely cone of the rational heading density at the prior."""
    w = cal.prior[0]
    u = np.linspace(0.0, math.pi, 20001)
    dens = w * reach.wrapped_normal_pdf(u, cal.sigma) + (1 - w) / (2 * math.pi)
    inside = u[dens >= delta]
    return float(inside.max()) if len(inside) else 0.0


def study(cal: reach.Calibration, test: str, max_test: int, seed: int = 0) -> dict:
    """Areas (m^2) at the last look-ahead per sample: band set (gamma of the calibration and gamma = 0), cv-like
    reference, and whether the person turned out of the cone."""
    samples = subsample(make_samples(scene_tracks(scene_files(test)), cal.history, cal.horizon, cal.step),
                        max_test, seed)
    frozen = reach.Calibration(**{**cal.to_dict(), "gamma": 0.0, "prior": tuple(cal.prior),
                                  "margins": tuple(cal.margins)})
    half = _cone_half_width(cal, float(cal.options.get("delta", 0.1)))
    rows = []
    c0 = time.process_time()
    for s in samples:
        seen = [observed_heading(a, b) for a, b in zip(s.obs_positions[:-1], s.obs_positions[1:])]
        seen = [h for h in seen if h is not None]
        end = observed_heading(s.truth[0], s.truth[-1])
        dev = abs(reach.wrap_angle(end - seen[-1])) if seen and end is not None else 0.0
        areas = []
        for c in (cal, frozen):
            online = c.online(calibrated=False)
            online.observe(s.obs_times, s.obs_positions)
            areas.append(float(online.predict().areas()[-1]))
        v_hi = online.speeds[1]
        full = math.pi * (cal.r0 + v_hi * cal.horizon) ** 2
        rows.append((dev > half, areas[0], areas[1], full))
    turned = np.array([r[0] for r in rows])
    a1, a0, full = (np.array([r[k] for r in rows]) for k in (1, 2, 3))
    return {"n": len(rows), "cone_half_width": half, "turned": int(turned.sum()),
            "area": float(a1.mean()), "area_frozen": float(a0.mean()), "full_disk": float(full.mean()),
            "area_kept": float(a1[~turned].mean()) if (~turned).any() else math.nan,
            "area_turned": float(a1[turned].mean()) if turned.any() else math.nan,
            "share_near_full": float(np.mean(a1 > 0.5 * full)), "cpu_s": time.process_time() - c0}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", required=True, help="results of safeplan.evaluation with a bafrs:band entry")
    p.add_argument("--test", default="crowds_zara01")
    p.add_argument("--max-test", type=int, default=100)
    args = p.parse_args(argv)
    res = json.loads(Path(args.json).read_text())["bafrs:band"]
    raw = res["calibrations"][args.test]
    cal = reach.Calibration.from_dict(raw, args.json)
    out = study(cal, args.test, args.max_test)
    t = cal.horizon
    print(f"| fold | samples | cone half-width (rad) | turned out of the cone | mean area at {t:g} s (m²) | "
          f"kept to the cone | turned | gamma = 0 | full band disk | share > half the disk |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    print(f"| {args.test} | {out['n']} | {out['cone_half_width']:.2f} | {out['turned']} | {out['area']:.1f} | "
          f"{out['area_kept']:.1f} | {out['area_turned']:.1f} | {out['area_frozen']:.1f} | {out['full_disk']:.1f} | "
          f"{out['share_near_full']:.2f} |")
    print(f"(uncalibrated sets; {out['cpu_s']:.0f} CPU s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
