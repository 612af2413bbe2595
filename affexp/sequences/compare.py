"""What macros buy: the same goals planned with and without them, side by side.

Rows come from :func:`affexp.sequences.stage.run_sequences` - one per scenario and variant
(``atomic`` or ``macros``) with ``found``, ``depth`` (plan steps, a macro counting as one),
``actions`` (atomic actions executed), ``nodes_expanded``, ``plan_seconds``, ``uses_macro``
and the ground-truth ``success`` (None when the goal has no success criteria or no plan
was found).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from affexp.sequences.naming import is_macro

VARIANTS: tuple[str, ...] = ("atomic", "macros")


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else float("nan")


def comparison_metrics(rows: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Per variant: ``<variant>/found_rate``, ``success_rate`` (of all scenarios),
    ``nodes_expanded`` (mean), ``plan_seconds`` (total), ``depth`` and ``actions`` (mean over
    found plans), ``macro_plans`` (how many plans use a macro); then the ratios
    ``nodes_expanded_ratio`` and ``plan_seconds_ratio`` (macros / atomic) and
    ``success_rate_change`` (macros - atomic)."""
    out: dict[str, float] = {}
    for v in VARIANTS:
        rs = [r for r in rows if r["variant"] == v]
        found = [r for r in rs if r["found"]]
        out[f"{v}/scenarios"] = float(len(rs))
        out[f"{v}/found_rate"] = _mean([float(r["found"]) for r in rs])
        out[f"{v}/success_rate"] = _mean([float(bool(r["success"])) for r in rs])
        out[f"{v}/nodes_expanded"] = _mean([float(r["nodes_expanded"]) for r in rs])
        out[f"{v}/plan_seconds"] = float(sum(r["plan_seconds"] for r in rs))
        out[f"{v}/depth"] = _mean([float(r["depth"]) for r in found])
        out[f"{v}/actions"] = _mean([float(r["actions"]) for r in found])
        out[f"{v}/macro_plans"] = float(sum(bool(r["uses_macro"]) for r in rs))
    a, m = out["atomic/nodes_expanded"], out["macros/nodes_expanded"]
    out["nodes_expanded_ratio"] = m / a if a > 0 else float("nan")
    a, m = out["atomic/plan_seconds"], out["macros/plan_seconds"]
    out["plan_seconds_ratio"] = m / a if a > 0 else float("nan")
    out["success_rate_change"] = out["macros/success_rate"] - out["atomic/success_rate"]
    return out


def compare_rows(rows: Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    """One table row per scenario: both variants' plan, depth, nodes expanded and success."""
    by: dict[str, dict[str, Mapping[str, Any]]] = {}
    for r in rows:
        by.setdefault(r["scenario"], {})[r["variant"]] = r
    names = list(by)
    table: dict[str, list[Any]] = {"scenario": names, "goal": [next(iter(by[n].values()))["goal"] for n in names]}
    for v in VARIANTS:
        table[f"{v}_plan"] = [" ".join(by[n][v]["plan"]) if v in by[n] else "" for n in names]
        for key in ("depth", "nodes_expanded", "plan_seconds", "success"):
            table[f"{v}_{key}"] = [by[n][v][key] if v in by[n] else None for n in names]
    return table


def comparison_figure(rows: Sequence[Mapping[str, Any]]) -> Any:
    """Left: nodes expanded per scenario, atomic vs macros (log scale; a point below the
    diagonal is a saving). Right: found and success rates of the two variants."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    table = compare_rows(rows)
    metrics = comparison_metrics(rows)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.5))
    a = np.asarray([x if x is not None else np.nan for x in table["atomic_nodes_expanded"]], dtype=float)
    m = np.asarray([x if x is not None else np.nan for x in table["macros_nodes_expanded"]], dtype=float)
    used = np.asarray([any(is_macro(p) for p in s.split()) for s in table["macros_plan"]])
    for mask, color, label in ((~used, "0.5", "plan without a macro"), (used, "tab:blue", "plan uses a macro")):
        points: dict[tuple[float, float], int] = {}
        for x, y in zip(a[mask] + 1, m[mask] + 1):
            points[(float(x), float(y))] = points.get((float(x), float(y)), 0) + 1
        if not points:
            continue
        xy = np.array(list(points))
        n = np.array(list(points.values()))
        ax0.scatter(xy[:, 0], xy[:, 1], s=18 + 6 * n, c=color, alpha=0.8, label=label)
        for (x, y), k in points.items():  # scenes with the very same counts share a point
            if k > 1:
                ax0.annotate(f"x{k}", (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7)
    top = float(np.nanmax(np.concatenate([a, m, [1.0]]))) + 2
    ax0.plot([1, top], [1, top], "k--", lw=0.8)
    ax0.set_xscale("log")
    ax0.set_yscale("log")
    ax0.set_xlabel("nodes expanded + 1, atomic actions only")
    ax0.set_ylabel("nodes expanded + 1, with macros")
    ax0.set_title(f"nodes expanded per scene (ratio of means {metrics['nodes_expanded_ratio']:.2f})")
    ax0.legend(fontsize=8)
    x = np.arange(2)
    width = 0.38
    for k, v in enumerate(("atomic", "macros")):
        ax1.bar(x + (k - 0.5) * width, [metrics[f"{v}/found_rate"], metrics[f"{v}/success_rate"]], width, label=v)
    ax1.set_xticks(x, ["plan found", "ground-truth success"])
    ax1.set_ylim(0, 1.05)
    ax1.set_title("rates over all scenarios")
    ax1.legend(fontsize=8)
    fig.tight_layout()
    return fig
