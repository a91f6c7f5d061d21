"""The standard evaluation of predictors on real people: leave one scene out over ETH/UCY, at equal coverage.

Protocol: five test scenes, biwi_eth, biwi_hotel, the university scenes (students001 + students003, "univ"),
crowds_zara01 and crowds_zara02; uni_examples and crowds_zara03 are used for training only. For each test scene
a predictor is calibrated (`reach.calibrate`: model fitted on half the training tracks, conformal margins per
look-ahead on the other half) on the tracks of every other file, and evaluated on the test scene's tracks:
3.2 s of observed history (8 samples at 0.4 s), look-aheads 0.4 to 3.2 s, coverage (the share of true positions
inside the calibrated set, with its 95 % Wilson interval) and the mean area of the sets per look-ahead.
Samples of a track do not overlap in time (one every history + horizon seconds); the number of samples is capped
(`max_samples`) to keep the grid predictors' cost in minutes.

The margins are calibrated with coverage "every_group" by default (`reach.group_conformal`): the groups are the
training scenes (`scene_group`: the test scenes' names, students001 and students003 together as "univ", and
uni_examples and crowds_zara03 each their own), at most PER_GROUP[kind] samples of each, and the margin per
look-ahead is the largest of the groups' own conformal quantiles, so that the coverage holds for a held-out scene
like any one of the training scenes. `coverage="pooled"` gives the pooled quantile of PROTOCOL[kind] samples.

    safeplan calibrate --train loso:biwi_eth --predictor bafrs:band --alpha 0.05 --out cal.toml
    safeplan evaluate-prediction --cal cal.toml --test biwi_eth
    python -m safeplan.evaluation [--predictors cv frs bayes bafrs] [--out docs/results/prediction.md]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import reach

from .errors import SafeplanError
from .evaluation_report import plot_results, results_table, write_results_page
from .recorded import SCENES, load_recording
from .sweep.options import positive_float, positive_int

#: test scene name -> its recording files
TEST_SCENES = {"biwi_eth": ("biwi_eth",), "biwi_hotel": ("biwi_hotel",), "univ": ("students001", "students003"),
               "crowds_zara01": ("crowds_zara01",), "crowds_zara02": ("crowds_zara02",)}
TRAIN_ONLY = ("uni_examples", "crowds_zara03")
PREDICTOR_KINDS = ("cv", "frs", "bayes", "bafrs")
#: calibration settings per predictor kind in the standard protocol: (max calibration samples, shrink)
PROTOCOL = {"cv": (400, False), "frs": (400, True), "bayes": (300, False), "bafrs": (150, False),
            "bafrs:band": (150, False), "frs:band": (400, True)}
#: calibration samples per training scene with coverage "every_group", per predictor kind (others: 40)
PER_GROUP = {"cv": 200, "frs": 200, "bayes": 60, "bafrs": 40, "bafrs:band": 40, "frs:band": 200}
#: the coverage of the protocol and of `safeplan calibrate` unless told otherwise
DEFAULT_COVERAGE = "every_group"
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


def scene_group(recording: str) -> str:
    """The calibration group of a recording: the test scene it belongs to (students001 and students003 are the
    one test scene "univ": the same place and camera), else the recording itself."""
    for test, files in TEST_SCENES.items():
        if recording in files:
            return test
    return recording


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
                     options: dict | None = None, progress: bool = False,
                     coverage: str = DEFAULT_COVERAGE) -> reach.Calibration:
    """`reach.calibrate` on the tracks of the recordings `train`.

    Parameters
    ----------
    train : sequence of str
        Recording names (`safeplan.recorded.SCENES`).
    predictor : str, optional
        The predictor kind (default "bafrs").
    alpha : float, optional
        Miscoverage (default 0.05).
    horizon, step, history : float, optional
        Seconds (defaults 3.2, 0.4, 3.2).
    max_samples : int or None, optional
        Calibration samples: of each training scene with "every_group" (default PER_GROUP[kind]), in all with
        "pooled" (default PROTOCOL[kind]).
    shrink : bool or None, optional
        Signed scores (default PROTOCOL[kind]).
    seed : int, optional
        Seed of the split and the sample choice.
    data : str or None, optional
        Another directory of ETH/UCY recordings (default the shipped ones).
    options : dict or None, optional
        The predictor's options.
    progress : bool, optional
        Show progress bars.
    coverage : {"every_group", "pooled"}, optional
        "every_group" (default): margins that hold in every training scene (`scene_group` labels the tracks);
        "pooled": the pooled conformal quantile.

    Returns
    -------
    reach.Calibration
        The calibration; its `data` names the recordings.
    """
    default_n, default_shrink = PROTOCOL.get(predictor, (200, False))
    if coverage == "every_group":
        default_n = PER_GROUP.get(predictor, 40)
    tracks, groups = [], []
    for name in train:
        got = scene_tracks([name], data)
        tracks.extend(got)
        groups.extend([scene_group(name)] * len(got))
    return reach.calibrate(tracks, predictor=predictor, alpha=alpha, horizon=horizon, step=step, history=history,
                           max_samples=default_n if max_samples is None else max_samples,
                           shrink=default_shrink if shrink is None else shrink, seed=seed,
                           data="ETH/UCY " + " ".join(train), options=options, progress=progress,
                           coverage=coverage, groups=groups if coverage == "every_group" else None)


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
                        log=None, coverage: str = DEFAULT_COVERAGE) -> dict:
    """The protocol for every predictor and test scene: {predictor: {"scenes": {test: evaluation}, "pooled":
    evaluation, "calibrations": {test: dict}, "cpu_seconds": {test: (calibrate, evaluate)}}}; `options`:
    {kind: predictor options}. A predictor name "kind:label" that is not a registered kind itself (as
    "bafrs:band" is) runs `kind` under that label (e.g. "bafrs:tube" with options {"bafrs:tube": {"mode": "tube"}},
    "bafrs:band:scaled" the kind "bafrs:band"). `coverage` is that of `calibrate_scenes`."""
    out = {}
    for name in predictors:
        kind = name if name in reach.calibration.PREDICTORS else name.rsplit(":", 1)[0]
        res = {"scenes": {}, "calibrations": {}, "cpu_seconds": {}}
        for test in tests:
            c0 = time.process_time()
            n_cal = (max_calibration or {}).get(name)
            cal = calibrate_scenes(training_files(test), kind, alpha, max_samples=n_cal, seed=seed, data=data,
                                   options=(options or {}).get(name), progress=progress, coverage=coverage)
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


def merge_results(parts) -> dict:
    """Results of several `leave_one_scene_out` runs as one: per predictor, the test scenes of every part (a
    later part replaces a scene of an earlier one), the pooled numbers recomputed over them.

    Parameters
    ----------
    parts : sequence of dict
        Results as `leave_one_scene_out` returns them (or as read from their --json files).

    Returns
    -------
    dict
        {predictor: {"scenes", "calibrations", "cpu_seconds", "pooled"}}, predictors in order of appearance and
        scenes in the order of TEST_SCENES.
    """
    out = {}
    for part in parts:
        for name, res in part.items():
            m = out.setdefault(name, {"scenes": {}, "calibrations": {}, "cpu_seconds": {}})
            for key in ("scenes", "calibrations", "cpu_seconds"):
                m[key].update(res[key])
    for m in out.values():
        rank = {s: i for i, s in enumerate(TEST_SCENES)}
        order = sorted(m["scenes"], key=lambda s: rank.get(s, len(rank)))
        for key in ("scenes", "calibrations", "cpu_seconds"):
            m[key] = {s: m[key][s] for s in order}
        m["pooled"] = pool(m["scenes"].values())
    return out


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
                   help="calibration samples: of each training scene with --coverage every_group, in all with "
                        "pooled (default per predictor)")
    p.add_argument("--coverage", choices=reach.group_conformal.COVERAGES, default=DEFAULT_COVERAGE,
                   help="every_group (default): margins that hold in every training scene (for a held-out "
                        "scene); pooled: the conformal quantile of all calibration samples")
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
                           seed=args.seed, coverage=args.coverage)
    cal.save(out, overwrite=True)
    print(f"{cal.predictor}: speed {cal.speed:.3f} m/s, sigma {cal.sigma:.3f} rad, P(rational) {cal.prior[0]:.3f}, "
          f"{cal.n_calibration} calibration samples ({time.process_time() - t0:.1f} CPU s)")
    print("margins (m): " + ", ".join(f"{t:.1f} s: {m:.3f}" for t, m in zip(cal.lookaheads, cal.margins)))
    if cal.groups:
        print(f"coverage every_group: the largest of the quantiles of {len(cal.groups)} groups")
        for g, n, q in zip(cal.groups, cal.group_samples, cal.group_margins):
            print(f"  {g:16s} {n:4d} samples: " + ", ".join(f"{m:.3f}" for m in q))
        print("deciding group per look-ahead: " + ", ".join(cal.deciding_groups))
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
    p.add_argument("--max-calibration", type=int, default=None,
                   help="calibration samples (of each training scene with every_group; default per predictor)")
    p.add_argument("--coverage", choices=reach.group_conformal.COVERAGES, default=DEFAULT_COVERAGE,
                   help="every_group (default): margins that hold in every training scene; pooled: one quantile")
    p.add_argument("--out", default=None, help="results page to write (e.g. docs/results/prediction.md)")
    p.add_argument("--json", default=None, help="also write every number as JSON to this file")
    p.add_argument("--from-json", nargs="+", default=None, metavar="FILE",
                   help="rebuild the table and page from --json files (no runs); several files are merged "
                        "(predictors and test scenes; pooled numbers recomputed)")
    p.add_argument("--plot", nargs="+", default=None, metavar="PREDICTOR",
                   help="the predictors drawn in the figure (default all)")
    p.add_argument("--command", default=None, help="with --from-json: the command(s) that produced the file")
    args = p.parse_args(argv)
    max_cal = {k: args.max_calibration for k in args.predictors} if args.max_calibration else None
    options = {"bafrs:tube": {"mode": "tube"}, "bafrs:band:scaled": {"speed_scaled": True},
               "frs:band:scaled": {"speed_scaled": True}, "bafrs:band:q10": {"band_quantiles": [0.1, 0.9]}}
    if args.from_json:
        res = merge_results([json.loads(Path(f).read_text()) for f in args.from_json])
    else:
        res = leave_one_scene_out(args.predictors, args.alpha, tuple(args.tests), args.max_test, max_cal,
                                  options=options, log=lambda s: print(s, flush=True), coverage=args.coverage)
    print(results_table(res))
    command = args.command or ("python -m safeplan.evaluation " + " ".join(argv if argv is not None else sys.argv[1:]))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1, default=float))
    if args.out:
        out = Path(args.out)
        fig = out.with_suffix(".png")
        plot_results({k: r["pooled"] for k, r in res.items() if args.plot is None or k in args.plot}, fig,
                     title="pooled over the test scenes")
        write_results_page(res, out, command.strip(), figure=fig.name)
        print(f"wrote {out} and {fig}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
