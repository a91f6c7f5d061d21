"""Benchmark of calibration on real people: CPU time per calibrated prediction and the LOSO results table.

Part 1 (always): for every predictor kind, the CPU seconds of one calibration sample (an OnlinePredictor fed
3.2 s of a recorded track and asked for 3.2 s of sets, then scored), median of --repeats runs of 20 samples of
the biwi_eth fold's training tracks, and the extrapolated time of a default calibration.
Part 2 (--loso): the full leave-one-scene-out protocol (`safeplan.evaluation`) with its table, and with --out the
results page (docs/results/prediction.md) and its figure.

    python benchmarks/bench_calibration.py [--json] [--repeats 3] [--loso [--out docs/results/prediction.md]]
"""
from __future__ import annotations

import os
import statistics
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _common import emit, parser  # noqa: E402

import reach  # noqa: E402
from reach.conformal import make_samples, score_samples, subsample  # noqa: E402
from safeplan import evaluation  # noqa: E402


def cpu_per_sample(kind: str, repeats: int, n: int = 20) -> tuple:
    """(median CPU s per calibration sample, all medians' inputs) on the biwi_eth fold's training tracks."""
    tracks = evaluation.scene_tracks(evaluation.training_files("biwi_eth"))
    cal = reach.calibrate(tracks, predictor=kind, max_samples=19)        # fitted model, margins irrelevant here
    samples = subsample(make_samples(tracks, 3.2, 3.2, 0.4), n, seed=1)
    score_samples(lambda: cal.online(calibrated=False), samples[:2])     # compile / warm up
    runs = []
    for _ in range(repeats):
        c0 = time.process_time()
        score_samples(lambda: cal.online(calibrated=False), samples)
        runs.append((time.process_time() - c0) / len(samples))
    return statistics.median(runs), runs


def main(argv=None):
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--loso", action="store_true", help="also run the full leave-one-scene-out protocol")
    p.add_argument("--out", default=None, help="with --loso: the results page to write")
    p.add_argument("--max-test", type=int, default=200)
    args = p.parse_args(argv)
    rows = []
    for kind in evaluation.PREDICTOR_KINDS:
        med, runs = cpu_per_sample(kind, args.repeats)
        n_cal = evaluation.PROTOCOL[kind][0]
        rows.append({"predictor": kind, "cpu_s_per_sample": med, "min": min(runs), "max": max(runs),
                     "calibration_samples": n_cal, "calibration_cpu_s": med * n_cal})
    emit("calibration cost per sample (CPU s, median of repeats)", rows, args.json,
         {"repeats": args.repeats, "samples_per_run": 20})
    if args.loso:
        argv2 = ["--max-test", str(args.max_test)] + (["--out", args.out] if args.out else [])
        evaluation.main(argv2)


if __name__ == "__main__":
    main()
