"""Timing for the benchmark scripts: the best wall (and CPU) time of several runs (least
disturbed by other work on a shared machine), and the last result."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def timed(fn: Callable[[], T], repeats: int) -> tuple[T, float]:
    """``fn``'s last result and its best wall time in seconds over ``repeats`` runs."""
    best, out = math.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return out, best  # type: ignore[return-value]


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """``fn``'s best wall time in seconds over ``repeats`` runs."""
    return timed(fn, repeats)[1]


def timed_cpu(fn: Callable[[], T], repeats: int) -> tuple[T, float, float]:
    """``fn``'s last result, its best wall time and its best CPU time (this process, all
    threads) in seconds over ``repeats`` runs; CPU time is less disturbed than wall time
    when other jobs share the machine."""
    best_wall = best_cpu = math.inf
    out = None
    for _ in range(repeats):
        c, t = time.process_time(), time.perf_counter()
        out = fn()
        best_wall, best_cpu = min(best_wall, time.perf_counter() - t), min(best_cpu, time.process_time() - c)
    return out, best_wall, best_cpu  # type: ignore[return-value]
