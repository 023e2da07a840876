"""Tiny benchmark harness: time a callable, print one JSON object per figure.

Every figure reports the median over ``runs`` timed calls (after warm-up) and, where the
benchmark has one, a baseline measured in the same run so that ratios survive a noisy machine.
"""
from __future__ import annotations

import json
import statistics
import sys
import time
from typing import Any, Callable


def time_call(fn: Callable[[], Any], runs: int = 50, warmup: int = 3, inner: int = 1) -> list[float]:
    """Return ``runs`` wall-clock durations in seconds, each the mean over ``inner`` calls."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        out.append((time.perf_counter() - t0) / inner)
    return out


def report(name: str, seconds: list[float], unit: str = "ms", **extra: Any) -> dict:
    """Print one JSON line: name, median (in ``unit``), unit, runs, plus ``extra`` fields."""
    scale = {"s": 1.0, "ms": 1e3, "us": 1e6}[unit]
    fig = {"name": name, "median": round(statistics.median(seconds) * scale, 4), "unit": unit,
           "runs": len(seconds)}
    fig.update(extra)
    print(json.dumps(fig), flush=True)
    sys.stdout.flush()
    return fig
