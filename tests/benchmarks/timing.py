"""Timing for the benchmark scripts: the best wall time of several runs (least disturbed by
other work on a shared machine), and the last result."""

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
