"""Helpers shared by the benchmark scripts (imported as ``_common``: each script runs with this folder first on sys.path).

A stated speed target is printed as one line ``[met] WHAT: MEASURED`` or ``[MISSED] WHAT: MEASURED``
(see :func:`target`); ``python -m benchmarks`` collects these lines into the page's table of targets.
"""

from __future__ import annotations

import math
import time
import tracemalloc
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def target(what: str, measured: str, ok: bool) -> str:
    """The line stating a target and whether this run met it: ``[met] what: measured``."""
    return f"[{'met' if ok else 'MISSED'}] {what}: {measured}"


def best_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    """Minimum wall time of ``repeats`` calls (s) and the last call's value."""
    best, value = math.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        value = fn()
        best = min(best, time.perf_counter() - start)
    return best, value


def best_of(fn: Callable[[], Any], repeats: int = 3) -> float:
    """Minimum wall time of ``repeats`` calls, s."""
    return best_time(fn, repeats)[0]


def traced_peak(fn: Callable[[], Any]) -> tuple[int, Any]:
    """Peak of the memory Python allocates during one call of ``fn`` (tracemalloc; numpy arrays count), bytes."""
    tracemalloc.start()
    try:
        value = fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, value


def mib(n_bytes: float) -> str:
    """Bytes written in MiB (1 decimal)."""
    return f"{n_bytes / 2**20:.1f} MiB"


def fitted_exponent(sizes: Sequence[float], times: Sequence[float]) -> float:
    """Least-squares slope of log(time) against log(size): the exponent b of time ≈ a·size^b."""
    slope, _ = np.polyfit(np.log(np.asarray(sizes, float)), np.log(np.asarray(times, float)), 1)
    return float(slope)
