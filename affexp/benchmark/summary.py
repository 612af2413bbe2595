"""What the benchmark measures, from ``results.jsonl`` lines alone (docs/results_format.md).

Per goal, over the positives (scenes with a witness) and the negatives (no plan exists):

* ``success`` - the first plan reached the goal by ground truth (a positive without a plan
  fails), with its 95 % Wilson interval; ``success_replan`` the same with
  ``execute.replan=true`` (replanning when the monitor fires);
* ``false_plans`` - negatives that got a plan (should be none);
* ``extra_steps`` - median of plan length minus witness length over positives with a plan;
* ``noop_plans`` - executed plans with a step predicted to change nothing;
* ``nodes``, ``plan_s`` - mean nodes expanded and planning seconds per scene;
* monitor ``precision``/``recall`` against ground-truth failures of the first plan;
* ``positives_in_view``, ``success_in_view``, ``success_out_of_view`` - the positives whose
  goal object starts (at least partly) inside the scanner's field, and the success on those
  and on the rest (:mod:`affexp.benchmark.view`): no plan can be read off a scan that does
  not show the object.

Rates over several jobs (pipeline seeds) pool their scenes, so the interval is that of all
trials; :func:`per_job` keeps them apart for the spread.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from affexp.benchmark.view import goal_object_in_view
from affexp.execution.report import atomic_length
from affexp.simulators.spec import ScannerSpec

Z95 = 1.959963984540054


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (``(nan, nan)`` for ``n = 0``)."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def is_benchmark(results: Sequence[Mapping[str, Any]]) -> bool:
    return bool(results) and all("benchmark" in (r.get("meta") or {}) for r in results)


def _first(r: Mapping[str, Any]) -> Mapping[str, Any]:
    """The execution fields of the first plan (without replanning)."""
    return r.get("without_replan") or r


def _succeeded(ex: Mapping[str, Any]) -> bool:
    return bool(ex.get("executed")) and ex.get("success") is True


def goal_metrics(rows: Sequence[Mapping[str, Any]], scanner: ScannerSpec | None = None) -> dict[str, float]:
    """The metrics of one goal's results (see the module docstring); ``scanner`` is the
    job's (default: :class:`~affexp.simulators.spec.ScannerSpec`'s defaults)."""
    pos = [r for r in rows if r["meta"]["benchmark"]["kind"] == "positive"]
    neg = [r for r in rows if r["meta"]["benchmark"]["kind"] == "negative"]
    out: dict[str, float] = {"positives": float(len(pos)), "negatives": float(len(neg))}
    k = sum(_succeeded(_first(r)) for r in pos)
    lo, hi = wilson(k, len(pos))
    out.update(success=k / len(pos) if pos else math.nan, success_low=lo, success_high=hi)
    k2 = sum(_succeeded(r) for r in pos)
    out["success_replan"] = k2 / len(pos) if pos else math.nan
    out["plan_found"] = sum(r["plan_found"] for r in pos) / len(pos) if pos else math.nan
    out["false_plans"] = sum(r["plan_found"] for r in neg) / len(neg) if neg else math.nan
    extra = [atomic_length(r["plan"]) - r["meta"]["benchmark"]["witness_length"] for r in pos if r["plan_found"]]
    out["extra_steps"] = float(statistics.median(extra)) if extra else math.nan
    executed = [r for r in rows if r.get("executed")]
    out["noop_plans"] = float(sum(bool(r.get("noop_steps")) for r in executed))
    out["nodes"] = statistics.fmean(r["nodes_expanded"] for r in rows) if rows else math.nan
    out["plan_s"] = statistics.fmean(r["timings"]["plan_s"] for r in rows) if rows else math.nan
    out.update(monitor_scores(executed))
    seen = [(goal_object_in_view(r.get("scene"), scanner, int(r["meta"]["benchmark"].get("distractors") or 0)),
             _succeeded(_first(r))) for r in pos]
    inside = [ok for view, ok in seen if view is True]
    outside = [ok for view, ok in seen if view is False]
    out["positives_in_view"] = float(len(inside))
    out["success_in_view"] = sum(inside) / len(inside) if inside else math.nan
    out["success_out_of_view"] = sum(outside) / len(outside) if outside else math.nan
    return out


def monitor_scores(executed: Iterable[Mapping[str, Any]]) -> dict[str, float]:
    """Precision and recall of the monitor's detections (on the first plan's execution)
    against the ground truth: a detection claims the plan will fail."""
    tp = fp = fn = 0
    for r in executed:
        ex = _first(r)
        if ex.get("success") is None:
            continue
        detected, failed = bool(ex.get("detections")), ex.get("success") is False
        tp += detected and failed
        fp += detected and not failed
        fn += failed and not detected
    precision = tp / (tp + fp) if tp + fp else math.nan
    recall = tp / (tp + fn) if tp + fn else math.nan
    return {"monitor_precision": precision, "monitor_recall": recall, "monitor_detections": float(tp + fp),
            "first_failures": float(tp + fn)}


def benchmark_metrics(results: Sequence[Mapping[str, Any]], scanner: ScannerSpec | None = None) -> dict[str, float]:
    """``<goal>/<metric>`` for every goal, plus ``all/<metric>`` over every scene."""
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in results:
        groups.setdefault(str(r["goal"]), []).append(r)
    out: dict[str, float] = {}
    for goal, rows in sorted(groups.items()):
        out.update({f"{goal}/{k}": v for k, v in goal_metrics(rows, scanner).items()})
    out.update({f"all/{k}": v for k, v in goal_metrics(list(results), scanner).items()})
    return out


def per_job(jobs: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, dict[str, float]]:
    """:func:`benchmark_metrics` of each job (keyed as given)."""
    return {name: benchmark_metrics(rows) for name, rows in jobs.items()}
