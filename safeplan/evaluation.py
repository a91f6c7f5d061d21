"""The standard evaluation of predictors on real people: leave one scene out over ETH/UCY, at equal coverage.

Protocol: five test scenes, biwi_eth, biwi_hotel, the university scenes (students001 + students003, "univ"),
crowds_zara01 and crowds_zara02; uni_examples and crowds_zara03 are used for training only. For each test scene
a predictor is calibrated (`reach.calibrate`: model fitted on half the training tracks, conformal margins per
look-ahead on the other half) on the tracks of every other file, and evaluated on the test scene's tracks:
3.2 s of observed history (8 samples at 0.4 s), look-aheads 0.4 to 3.2 s, coverage (the share of true positions
inside the calibrated set, with its 95 % Wilson interval) and the mean area of the sets per look-ahead.
Samples of a track do not overlap in time (one every history + horizon seconds); the number of samples is capped
(`max_samples`) to keep the grid predictors' cost in minutes.

    safeplan calibrate --train biwi_hotel crowds_zara01 ... --predictor bafrs --alpha 0.05 --out cal.toml
    safeplan evaluate-prediction --cal cal.toml --test biwi_eth
    python -m safeplan.evaluation [--predictors cv frs bayes bafrs] [--out docs/results/prediction.md]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

import reach

from .sweep.options import positive_float, positive_int
from .errors import SafeplanError
from .recorded import SCENES, load_recording

#: test scene name -> its recording files
TEST_SCENES = {"biwi_eth": ("biwi_eth",), "biwi_hotel": ("biwi_hotel",), "univ": ("students001", "students003"),
               "crowds_zara01": ("crowds_zara01",), "crowds_zara02": ("crowds_zara02",)}
TRAIN_ONLY = ("uni_examples", "crowds_zara03")
PREDICTOR_KINDS = ("cv", "frs", "bayes", "bafrs")
#: calibration settings per predictor kind in the standard protocol: (max calibration samples, shrink)
PROTOCOL = {"cv": (400, False), "frs": (400, True), "bayes": (300, False), "bafrs": (150, False),
            "bafrs:band": (150, False), "frs:band": (400, True)}
#: the predictor names of the command line beyond the kinds: a registered kind, or "kind:label" with options
EXTRA_PREDICTORS = {"bafrs:tube": "the BA-FRS in tube mode (any speed up to the model's)",
                    "bafrs:band": "the BA-FRS whose speed band follows the observed speed",
                    "frs:band": "the full FRS disk of the top speed of that band",
                    "bafrs:band:scaled": "bafrs:band with speed-scaled scores (margins in seconds times the "
                                         "person's top speed)",
                    "frs:band:scaled": "frs:band with speed-scaled scores",
                    "bafrs:band:q10": "bafrs:band with the band's quantiles 0.1 and 0.9 (a narrower band)"}


class EvaluationError(SafeplanError):
    """A scene, calibration file or output that the evaluation cannot use."""


def scene_files(test: str) -> tuple:
    """The recording files of a test scene (one of TEST_SCENES, or a single recording's name)."""
    if test in TEST_SCENES:
        return TEST_SCENES[test]
    if test in SCENES:
        return (test,)
    raise EvaluationError(f"test scene {test!r} is not one of {', '.join(TEST_SCENES)} (or a recording: "
                          f"{', '.join(SCENES)})")


def training_files(test: str) -> tuple:
    """Every recording but the test scene's (leave one scene out)."""
    held = set(scene_files(test))
    return tuple(s for s in SCENES if s not in held)


def scene_tracks(scenes, data: str | None = None) -> list:
    """The tracks (`safeplan.recorded.Track`: .times, .positions) of the named recordings."""
    out = []
    for s in scenes:
        if s not in SCENES:
            raise EvaluationError(f"scene {s!r} is not one of {', '.join(SCENES)}")
        out.extend(load_recording(s, data).tracks)
    return out


def calibrate_scenes(train, predictor: str = "bafrs", alpha: float = 0.05, *, horizon: float = 3.2,
                     step: float = 0.4, history: float = 3.2, max_samples: int | None = None,
                     shrink: bool | None = None, seed: int = 0, data: str | None = None,
                     options: dict | None = None, progress: bool = False) -> reach.Calibration:
    """`reach.calibrate` on the tracks of the recordings `train` (defaults of max_samples and shrink from
    PROTOCOL for the kind)."""
    default_n, default_shrink = PROTOCOL.get(predictor, (200, False))
    tracks = scene_tracks(train, data)
    return reach.calibrate(tracks, predictor=predictor, alpha=alpha, horizon=horizon, step=step, history=history,
                           max_samples=default_n if max_samples is None else max_samples,
                           shrink=default_shrink if shrink is None else shrink, seed=seed,
                           data="ETH/UCY " + " ".join(train), options=options, progress=progress)


def evaluate_scene(cal: reach.Calibration, test: str, max_samples: int | None = 300, seed: int = 0,
                   data: str | None = None, progress: bool = False) -> dict:
    """`cal.evaluate` on the tracks of a test scene (see `reach.Calibration.evaluate` for the keys)."""
    return cal.evaluate(scene_tracks(scene_files(test), data), max_samples=max_samples, seed=seed, progress=progress)


def pool(evaluations) -> dict:
    """Pooled coverage (with its Wilson interval) and mean area over several evaluations of one predictor."""
    evs = list(evaluations)
    n = np.sum([e["n"] for e in evs], axis=0)
    covered = np.sum([e["covered"] for e in evs], axis=0)
    area = np.sum([np.asarray(e["area_mean"]) * np.asarray(e["n"]) for e in evs], axis=0) / n
    lo, hi = reach.wilson_interval(covered, n)
    return {"lookahead": evs[0]["lookahead"], "n": n.tolist(), "covered": covered.tolist(),
            "coverage": (covered / n).tolist(), "wilson_lo": lo.tolist(), "wilson_hi": hi.tolist(),
            "area_mean": area.tolist()}


def leave_one_scene_out(predictors=PREDICTOR_KINDS, alpha: float = 0.05, tests=tuple(TEST_SCENES),
                        max_test: int | None = 300, max_calibration: dict | None = None, seed: int = 0,
                        data: str | None = None, options: dict | None = None, progress: bool = False,
                        log=None) -> dict:
    """The protocol for every predictor and test scene: {predictor: {"scenes": {test: evaluation}, "pooled":
    evaluation, "calibrations": {test: dict}, "cpu_seconds": {test: (calibrate, evaluate)}}}; `options`:
    {kind: predictor options}. A predictor name "kind:label" that is not a registered kind itself (as
    "bafrs:band" is) runs `kind` under that label (e.g. "bafrs:tube" with options {"bafrs:tube": {"mode": "tube"}},
    "bafrs:band:scaled" the kind "bafrs:band")."""
    out = {}
    for name in predictors:
        kind = name if name in reach.calibration.PREDICTORS else name.rsplit(":", 1)[0]
        res = {"scenes": {}, "calibrations": {}, "cpu_seconds": {}}
        for test in tests:
            c0 = time.process_time()
            n_cal = (max_calibration or {}).get(name)
            cal = calibrate_scenes(training_files(test), kind, alpha, max_samples=n_cal, seed=seed, data=data,
                                   options=(options or {}).get(name), progress=progress)
            c1 = time.process_time()
            ev = evaluate_scene(cal, test, max_samples=max_test, seed=seed, data=data, progress=progress)
            c2 = time.process_time()
            res["scenes"][test] = ev
            res["calibrations"][test] = cal.to_dict()
            res["cpu_seconds"][test] = (c1 - c0, c2 - c1)
            if log is not None:
                log(f"{name:6s} {test:14s} calibrate {c1 - c0:7.1f} s  evaluate {c2 - c1:7.1f} s  coverage "
                    f"{min(ev['coverage'][1:]):.3f}..{max(ev['coverage'][1:]):.3f}  area@{ev['lookahead'][-1]:g}s "
                    f"{ev['area_mean'][-1]:.2f} m2")
        res["pooled"] = pool(res["scenes"].values())
        out[name] = res
    return out


# -- reports ----------------------------------------------------------------------------------------------------

def results_table(results: dict) -> str:
    """Markdown tables: pooled coverage and mean area per look-ahead for every predictor, then the worst scene."""
    kinds = list(results)
    look = results[kinds[0]]["pooled"]["lookahead"][1:]
    head = "| predictor | " + " | ".join(f"{t:.1f} s" for t in look) + " |"
    sep = "|---|" + "---|" * len(look)
    lines = ["Pooled coverage over the test scenes (95 % Wilson interval):", "", head, sep]
    for k in kinds:
        p = results[k]["pooled"]
        lines.append(f"| {k} | " + " | ".join(f"{c:.3f} [{lo:.3f}, {hi:.3f}]" for c, lo, hi in
                                               zip(p["coverage"][1:], p["wilson_lo"][1:], p["wilson_hi"][1:])) + " |")
    lines += ["", "Lowest coverage of any single test scene:", "", head, sep]
    for k in kinds:
        sc = results[k]["scenes"]
        worst = np.min([sc[s]["coverage"][1:] for s in sc], axis=0)
        which = [min(sc, key=lambda s, j=j: sc[s]["coverage"][j + 1]) for j in range(len(look))]
        lines.append(f"| {k} | " + " | ".join(f"{w:.3f} ({s})" for w, s in zip(worst, which)) + " |")
    lines += ["", "Mean area of the calibrated sets (m²), pooled:", "", head, sep]
    for k in kinds:
        lines.append(f"| {k} | " + " | ".join(f"{a:.2f}" for a in results[k]["pooled"]["area_mean"][1:]) + " |")
    lines += ["", "Fitted model and margins per test scene (speed m/s, sigma rad, P(rational), margin at the "
              "last look-ahead m, calibration samples):", "", "| predictor | test scene | speed | sigma | "
              "P(rational) | margin | n | CPU s (calibrate, evaluate) |", "|---|---|---|---|---|---|---|---|"]
    for k in kinds:
        for s, c in results[k]["calibrations"].items():
            cpu = results[k]["cpu_seconds"][s]
            lines.append(f"| {k} | {s} | {c['speed']:.2f} | {c['sigma']:.3f} | {c['prior'][0]:.3f} | "
                         f"{c['margins'][-1]:.2f} | {c['n_calibration']} | {cpu[0]:.0f}, {cpu[1]:.0f} |")
    return "\n".join(lines) + "\n"


def plot_results(evaluations: dict, path, title: str = "") -> Path:
    """Coverage (with Wilson intervals) and mean area against look-ahead, one line per entry of `evaluations`
    ({label: evaluation}); written to `path` (PNG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for label, ev in evaluations.items():
        t = np.asarray(ev["lookahead"][1:])
        c = np.asarray(ev["coverage"][1:])
        lo, hi = np.asarray(ev["wilson_lo"][1:]), np.asarray(ev["wilson_hi"][1:])
        a1.errorbar(t, c, yerr=[np.maximum(c - lo, 0.0), np.maximum(hi - c, 0.0)], marker="o", capsize=3,
                    label=label)
        a2.plot(t, ev["area_mean"][1:], marker="o", label=label)
    a1.set_xlabel("look-ahead (s)")
    a1.set_ylabel("coverage")
    a1.set_ylim(0.8, 1.005)
    a1.axhline(0.95, color="k", lw=0.8, ls="--")
    a2.set_xlabel("look-ahead (s)")
    a2.set_ylabel("mean set area (m²)")
    a2.set_yscale("log")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _machine() -> str:
    import os
    return f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, {platform.system()}"


def write_results_page(results: dict, path, command: str, figure: str | None = None) -> Path:
    """The results page (Markdown): command, date, machine and the tables."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# Prediction on real people: leave one scene out (ETH/UCY)", "",
             f"Command: `{command}`  ", f"Date: {datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}  ",
             f"Machine: {_machine()}", "",
             "Every predictor is calibrated with `reach.calibrate` (alpha = 0.05, history 3.2 s, look-aheads every "
             "0.4 s to 3.2 s) on the recordings other than the test scene, and evaluated on the test scene. "
             "See `docs/guide/real_people.md` for the protocol.", ""]
    if figure:
        lines += [f"![coverage and area against look-ahead]({figure})", ""]
    lines.append(results_table(results))
    path.write_text("\n".join(lines))
    return path


# -- command line -----------------------------------------------------------------------------------------------

def _alpha(text: str) -> float:
    """An argparse type: a miscoverage strictly between 0 and 1."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must lie strictly between 0 and 1, got {text}")
    return value


def add_calibrate_parser(sub) -> None:
    """`safeplan calibrate`: fit and calibrate a predictor on recordings, write a calibration file."""
    p = sub.add_parser("calibrate", help="calibrate a predictor on ETH/UCY recordings (conformal coverage)",
                       description="Fit the person model on half the training tracks and choose the conformal "
                                   "margin per look-ahead on the other half; writes a TOML calibration file.")
    p.add_argument("--train", nargs="+", required=True, metavar="SCENE",
                   help=f"training recordings ({', '.join(SCENES)}), or 'loso:TEST' for every file but TEST's")
    p.add_argument("--predictor", default="bafrs", choices=sorted(reach.calibration.PREDICTORS),
                   help="the predictor to calibrate (default bafrs)")
    p.add_argument("--alpha", type=_alpha, default=0.05, help="miscoverage (default 0.05: 95 %% coverage)")
    p.add_argument("--horizon", type=positive_float, default=3.2, help="longest look-ahead, s (default 3.2)")
    p.add_argument("--step", type=positive_float, default=0.4, help="between look-aheads, s (default 0.4)")
    p.add_argument("--history", type=positive_float, default=3.2,
                   help="observed history before each prediction, s (default 3.2)")
    p.add_argument("--max-samples", type=positive_int, default=None,
                   help="calibration samples (default per predictor)")
    p.add_argument("--shrink", action="store_true", default=None, help="allow negative margins (signed scores)")
    p.add_argument("--seed", type=int, default=0, help="seed of the split of tracks (default 0)")
    p.add_argument("--out", required=True, help="the calibration file to write (.toml)")
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=cmd_calibrate)


def add_evaluate_parser(sub) -> None:
    """`safeplan evaluate-prediction`: coverage and area of a calibration on a test scene."""
    p = sub.add_parser("evaluate-prediction", help="coverage and area of a calibrated predictor on a test scene",
                       description="Table and figure of coverage (95 %% Wilson intervals) and mean area against "
                                   "look-ahead of a calibration file on a test scene's tracks.")
    p.add_argument("--cal", required=True, help="a calibration file (safeplan calibrate --out)")
    p.add_argument("--test", required=True, help=f"test scene: {', '.join(TEST_SCENES)} (or one recording)")
    p.add_argument("--max-samples", type=positive_int, default=300, help="test samples (default 300)")
    p.add_argument("--seed", type=int, default=0, help="seed of the choice of samples (default 0)")
    p.add_argument("--figure", default=None, help="figure to write (default: <cal>-<test>.png next to --cal)")
    p.add_argument("--force", action="store_true", help="replace an existing figure")
    p.add_argument("--json", action="store_true", help="print the evaluation as JSON")
    p.set_defaults(func=cmd_evaluate)


def _train_list(items) -> tuple:
    out = []
    for it in items:
        out.extend(training_files(it[5:]) if it.startswith("loso:") else [it])
    return tuple(dict.fromkeys(out))


def _reach_errors(fn):
    """Report reach's input errors (bad calibration files, too few tracks) as one-line CLI errors."""
    def wrapped(args):
        try:
            return fn(args)
        except reach.ReachError as exc:
            raise EvaluationError(str(exc)) from None
    wrapped.__name__, wrapped.__doc__ = fn.__name__, fn.__doc__
    return wrapped


@_reach_errors
def cmd_calibrate(args) -> int:
    out = Path(args.out)
    if out.exists() and not args.force:
        raise EvaluationError(f"{out} exists; use --force to replace it")
    t0 = time.process_time()
    cal = calibrate_scenes(_train_list(args.train), args.predictor, args.alpha, horizon=args.horizon,
                           step=args.step, history=args.history, max_samples=args.max_samples, shrink=args.shrink,
                           seed=args.seed)
    cal.save(out, overwrite=True)
    print(f"{cal.predictor}: speed {cal.speed:.3f} m/s, sigma {cal.sigma:.3f} rad, P(rational) {cal.prior[0]:.3f}, "
          f"{cal.n_calibration} calibration samples ({time.process_time() - t0:.1f} CPU s)")
    print("margins (m): " + ", ".join(f"{t:.1f} s: {m:.3f}" for t, m in zip(cal.lookaheads, cal.margins)))
    if not cal.ok:
        print(f"warning: infinite margins: fewer than {reach.conformal.min_samples(cal.alpha)} calibration samples "
              f"for alpha = {cal.alpha}", file=sys.stderr)
    print(f"wrote {out}")
    return 0


@_reach_errors
def cmd_evaluate(args) -> int:
    cal_path = Path(args.cal)
    cal = reach.Calibration.load(cal_path)
    fig = Path(args.figure) if args.figure else cal_path.with_name(f"{cal_path.stem}-{args.test}.png")
    if fig.exists() and not args.force:
        raise EvaluationError(f"{fig} exists; use --force to replace it (or --figure another path)")
    ev = evaluate_scene(cal, args.test, max_samples=args.max_samples, seed=args.seed)
    plot_results({f"{cal.predictor} on {args.test}": ev}, fig, title=f"{cal_path.name}: alpha = {cal.alpha}")
    if args.json:
        json.dump({"calibration": str(cal_path), "test": args.test, **ev}, sys.stdout, indent=2)
        print()
        return 0
    print(f"{cal.predictor} calibrated on {cal.data or '?'}; test {args.test}, {ev['n'][0]} samples")
    print(f"{'look-ahead s':>12} {'coverage':>9} {'Wilson 95 %':>17} {'mean area m2':>13}")
    for t, c, lo, hi, a in zip(ev["lookahead"][1:], ev["coverage"][1:], ev["wilson_lo"][1:], ev["wilson_hi"][1:],
                               ev["area_mean"][1:]):
        print(f"{t:12.1f} {c:9.3f}   [{lo:.3f}, {hi:.3f}] {a:13.2f}")
    print(f"wrote {fig}")
    return 0


def main(argv=None) -> int:
    """python -m safeplan.evaluation: the full protocol, a table, a figure and the results page."""
    p = argparse.ArgumentParser(description="Leave-one-scene-out evaluation of the calibrated predictors")
    p.add_argument("--predictors", nargs="+", default=list(PREDICTOR_KINDS),
                   choices=list(PREDICTOR_KINDS) + list(EXTRA_PREDICTORS),
                   help="; ".join(f"{k} is {v}" for k, v in EXTRA_PREDICTORS.items()))
    p.add_argument("--tests", nargs="+", default=list(TEST_SCENES), choices=list(TEST_SCENES))
    p.add_argument("--alpha", type=float, default=0.05)
    p.add_argument("--max-test", type=int, default=300, help="test samples per scene")
    p.add_argument("--max-calibration", type=int, default=None, help="calibration samples (default per predictor)")
    p.add_argument("--out", default=None, help="results page to write (e.g. docs/results/prediction.md)")
    p.add_argument("--json", default=None, help="also write every number as JSON to this file")
    p.add_argument("--from-json", default=None, help="rebuild the table and page from a --json file (no runs)")
    p.add_argument("--command", default=None, help="with --from-json: the command(s) that produced the file")
    args = p.parse_args(argv)
    max_cal = {k: args.max_calibration for k in args.predictors} if args.max_calibration else None
    options = {"bafrs:tube": {"mode": "tube"}, "bafrs:band:scaled": {"speed_scaled": True},
               "frs:band:scaled": {"speed_scaled": True}, "bafrs:band:q10": {"band_quantiles": [0.1, 0.9]}}
    if args.from_json:
        res = json.loads(Path(args.from_json).read_text())
    else:
        res = leave_one_scene_out(args.predictors, args.alpha, tuple(args.tests), args.max_test, max_cal,
                                  options=options, log=lambda s: print(s, flush=True))
    print(results_table(res))
    command = args.command or ("python -m safeplan.evaluation " + " ".join(argv if argv is not None else sys.argv[1:]))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1, default=float))
    if args.out:
        out = Path(args.out)
        fig = out.with_suffix(".png")
        plot_results({k: r["pooled"] for k, r in res.items()}, fig, title="pooled over the test scenes")
        write_results_page(res, out, command.strip(), figure=fig.name)
        print(f"wrote {out} and {fig}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
