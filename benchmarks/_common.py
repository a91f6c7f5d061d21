"""Shared helpers for the benchmarks: medians of repeated runs, a printed table, and --json output."""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per case (the median is reported)")
    return p


def median_time(fn, repeats: int, warmup: int = 1):
    """Run fn `warmup` times untimed, then `repeats` times; return (median seconds, all times, last result)."""
    result = None
    for _ in range(warmup):
        result = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, result


def emit(title: str, rows: list[dict], as_json: bool, meta: dict | None = None) -> None:
    """Print rows (dicts with the same keys) as an aligned table, or as JSON with --json."""
    if as_json:
        json.dump({"benchmark": title, "meta": meta or {}, "rows": rows}, sys.stdout, indent=2, default=float)
        print()
        return
    if not rows:
        print(f"{title}: no rows")
        return
    cols = list(rows[0].keys())

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    cells = [[fmt(r.get(c, "")) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    print(f"## {title}")
    if meta:
        print("  " + ", ".join(f"{k}={v}" for k, v in meta.items()))
    print("| " + " | ".join(c.ljust(w) for c, w in zip(cols, widths)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for row in cells:
        print("| " + " | ".join(v.ljust(w) for v, w in zip(row, widths)) + " |")
