"""The `safeplan` command line (also `python -m safeplan`).

    safeplan demo [--out out]                     the paper's misspecified-goal case, the three predictors
    safeplan run [SCENARIO] [--predictor bafrs|bayes|frs] [--planner nlp|spline] [--seed N] [--out DIR]
                 [--animate] [--json]             one closed-loop episode: metrics table, trajectory figure
    safeplan compare SCENARIO [--seeds N]         every predictor with every planner, one table
    safeplan list                                 the shipped scenarios
    safeplan check FILE...                        validate scenario files
    safeplan calibrate --train SCENE... --out cal.toml   calibrate a predictor on ETH/UCY (coverage 1 - alpha)
    safeplan evaluate-prediction --cal cal.toml --test biwi_eth   its coverage and area on a test scene

Files are never overwritten unless safeplan wrote them itself and they are unchanged since (it keeps a list
with checksums, `.safeplan-files.json`, in the output folder), or --force is given.

Each sub-command is a module of its own: `safeplan.cli_run`, `safeplan.cli_compare`, `safeplan.cli_demo`,
`safeplan.cli_files` (list, check), with what they share in `safeplan.cli_common`; `safeplan sweep`,
`calibrate` and `evaluate-prediction` come from `safeplan.sweep` and `safeplan.evaluation`. Every name stays
importable from here.
"""
from __future__ import annotations

import argparse
import sys

from .cli_common import _figures, _jsonable_metrics, _say
from .cli_compare import EPILOG_COMPARE, _aggregate, cmd_compare, compare_sweep
from .cli_demo import DEMO_TEXT, cmd_demo, demo_findings
from .cli_files import _is_sweep_file, cmd_check, cmd_list
from .cli_run import EPILOG_RUN, cmd_run
from .errors import SafeplanError
from .output_files import MANIFEST, CLIError, OutputDir
from .sweep import add_sweep_parser, sigterm_as_interrupt
from .sweep.command import exit_quietly_on_broken_pipe
from .sweep.options import nonnegative_int, positive_float, positive_int

# part of this module's API: the output folder's names, and the sub-commands' names from before they moved to
# their own modules
_MOVED = (MANIFEST, CLIError, OutputDir, DEMO_TEXT, _aggregate, _figures, _is_sweep_file, _jsonable_metrics, _say,
          compare_sweep, demo_findings)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="safeplan",
        description="Closed-loop simulation of a Dubins-car robot planning around people predicted by "
                    "Hamilton-Jacobi reachability (BA-FRS), a Bayesian predictor or the full FRS.",
        epilog="Start with `safeplan demo`; then `safeplan run --help`. Scenario files: the README, section 'Scenario files'.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    d = sub.add_parser("demo", help="run the paper's misspecified-goal case with the three predictors",
                       description="Run the default scenario (misspecified_goal) closed loop with the BA-FRS, the "
                                   "Bayesian predictor and the full FRS; write the metrics table, the trajectory "
                                   "figures and an animation.")
    d.add_argument("--out", default="out", help="output folder (default: out)")
    d.add_argument("--force", action="store_true", help="overwrite existing files of the same names")
    d.add_argument("--no-animate", action="store_true", help="skip the GIF (saves ~10 s)")
    d.add_argument("--duration", type=positive_float, help="shorten the episodes (s, > 0) for a quick look")
    d.add_argument("--no-progress", action="store_true", help="no progress bars")
    d.set_defaults(func=cmd_demo)

    r = sub.add_parser("run", help="run one closed-loop episode", epilog=EPILOG_RUN,
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Run one closed-loop episode and report its metrics.")
    r.add_argument("scenario", nargs="?", default=None,
                   help="scenario file or shipped name (default: misspecified_goal)")
    r.add_argument("--predictor", choices=["bafrs", "bayes", "frs"], help="override the scenario's predictor")
    r.add_argument("--planner", choices=["nlp", "spline"], help="override the scenario's planner")
    r.add_argument("--seed", type=nonnegative_int, help="override the scenario's seed (>= 0; the simulated people's "
                   "randomness)")
    r.add_argument("--duration", type=positive_float, help="override the scenario's duration (s, > 0)")
    r.add_argument("--out", help="output folder (default: out/<scenario>-<predictor>-<planner>-s<seed>)")
    r.add_argument("--animate", action="store_true", help="also write animation.gif")
    r.add_argument("--json", action="store_true", help="print one JSON object of the metrics (and nothing else "
                                                       "on stdout)")
    r.add_argument("--format", choices=["json", "npz"], default="json", help="episode log format (default json)")
    r.add_argument("--force", action="store_true", help="overwrite existing files of the same names")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    c = sub.add_parser("compare", help="every predictor with every planner on one scenario, one table",
                       epilog=EPILOG_COMPARE, formatter_class=argparse.RawDescriptionHelpFormatter,
                       description="Run every predictor with every planner (and several seeds) on a scenario.")
    c.add_argument("scenario", help="scenario file or shipped name")
    c.add_argument("--predictors", nargs="+", choices=["bafrs", "bayes", "frs"], default=["bafrs", "bayes", "frs"],
                   help="the predictors compared (default: all three)")
    c.add_argument("--planners", nargs="+", choices=["nlp", "spline"], default=["nlp", "spline"],
                   help="the planners compared (default: both)")
    c.add_argument("--seeds", type=positive_int, default=1, help="number of seeds, at least 1 (default 1)")
    c.add_argument("--seed", type=nonnegative_int, default=0, help="first seed, >= 0 (default 0)")
    c.add_argument("--duration", type=positive_float, help="override the scenario's duration (s, > 0)")
    c.add_argument("--jobs", type=positive_int, default=1, help="worker processes, at least 1 (default 1: in this "
                   "process)")
    c.add_argument("--out", help="also write compare.json, compare.md and one figure per planner here")
    c.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    c.add_argument("--force", action="store_true", help="overwrite existing files of the same names")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.set_defaults(func=cmd_compare)

    ls = sub.add_parser("list", help="list the shipped scenarios")
    ls.set_defaults(func=cmd_list)
    ck = sub.add_parser("check", help="validate scenario and sweep files")
    ck.add_argument("files", nargs="+", help="scenario or sweep files, or shipped names")
    ck.set_defaults(func=cmd_check)
    add_sweep_parser(sub)
    from .evaluation import add_calibrate_parser, add_evaluate_parser
    add_calibrate_parser(sub)
    add_evaluate_parser(sub)
    return p


def main(argv=None) -> int:
    """The `safeplan` command: returns the exit status (0 ok, 1 some episode failed, 2 bad input or usage,
    130 interrupted by SIGINT or SIGTERM)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        print("safeplan: error: a COMMAND is required", file=sys.stderr)
        return 2
    try:
        with sigterm_as_interrupt():
            code = int(args.func(args) or 0)
            sys.stdout.flush()
        return code
    except BrokenPipeError:       # `safeplan ... | head`: the reader left; not an error of ours
        return exit_quietly_on_broken_pipe()
    except SafeplanError as exc:
        print(f"safeplan: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("safeplan: interrupted", file=sys.stderr)
        return 130
