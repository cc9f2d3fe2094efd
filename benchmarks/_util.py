"""Small helpers shared by the benchmark scripts: medians over repeats and a result table."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_time(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time of `fn()` in seconds over `repeats` runs after `warmup` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def report(rows: list[tuple[str, str, str, bool]]) -> None:
    """Print (what, measured, target, met) rows as a markdown table."""
    print("| benchmark | median | target | met |")
    print("|---|---|---|---|")
    for what, got, target, ok in rows:
        print(f"| {what} | {got} | {target} | {'yes' if ok else 'NO'} |")
