"""Sweep summaries: per-group means with 95 % confidence intervals, the comparison tables and the paper's plots.

Input: a sweep's OUT/results.csv (one row per episode, see `safeplan.sweep`). Rows are grouped by scenario,
predictor, planner and the sweep's axes (seed excluded); per group and metric:
- rates (success, collision, reached_goal, collision_moving: a collision while the robot moved faster than
  `MOVING`, i.e. not a person walking into a robot that had stopped): the share of episodes, with the
  **Wilson score interval** (95 %),
  which stays inside [0, 1] and is not degenerate at 0 % or 100 % (a t interval would be [1, 1] for 3 of 3);
- every other metric: the mean over the episodes where it is defined, with the **Student t interval** (95 %),
  mean +- t_{0.975, n-1} s / sqrt(n) (none for n = 1), cut to the metric's range (coverage in [0, 1], times,
  distances and areas non-negative); time_to_goal is averaged over the episodes that reached the goal only
  (its n says how many);
- coverage of the recorded people by look-ahead: the pooled share inside / predicted over all episodes, with a
  Wilson interval over the pooled pairs (the pairs of one episode are not independent, so read it as a
  lower bound of the uncertainty).

Modules: `read` (the results table, complete rows only), `stats` (intervals, groups), `tables` (Markdown),
`figures` (matplotlib), `write` (write_summary, update_markdown, the command line).

`write_summary(out)` writes OUT/summary.csv (every group and statistic), OUT/summary.md (the tables) and
OUT/figures/*.png (matplotlib, Agg): success and collision rates, time to goal, minimum distance and planning time
against δ and against the prior for every scenario swept over them, the rates per scenario, and the
recorded-pedestrian coverage and conservativeness. `python -m safeplan.summary OUT [--update DOC.md]` re-makes
them from the CSV and can replace the text between `<!-- sweep-tables:begin -->` and `<!-- sweep-tables:end -->`
in a Markdown file with the tables.
"""
from .figures import plot_against, plot_rates, plot_recorded
from .read import axis_columns, read_results, summary_files
from .stats import (BEGIN, BOUNDS, DEFAULT_BOUNDS, END, MOVING, NON_GROUP, PLOT_METRICS, RATES, SUMMARY_METRICS, UNITS,
                    coverage_by_lookahead, mean_ci, summarize, t_quantile, wilson_ci)
from .tables import (CLOSED_LOOP_METRICS, HEADERS, at_base, base_value, closed_loop_tables, markdown_table,
                     recorded_tables)
from .write import main, summary_markdown, update_markdown, write_summary

__all__ = ["BEGIN", "END", "BOUNDS", "DEFAULT_BOUNDS", "MOVING", "NON_GROUP", "PLOT_METRICS", "RATES",
           "SUMMARY_METRICS", "UNITS", "CLOSED_LOOP_METRICS", "HEADERS",
           "read_results", "axis_columns", "summary_files", "t_quantile", "mean_ci", "wilson_ci", "summarize",
           "coverage_by_lookahead", "markdown_table", "base_value", "at_base", "closed_loop_tables",
           "recorded_tables", "plot_against", "plot_rates", "plot_recorded", "summary_markdown", "write_summary",
           "update_markdown", "main"]
