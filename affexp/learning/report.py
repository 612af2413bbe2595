"""The learning phase's report: what the thesis tabulates in 6.2, per action.

A report is a plain dict (logged to MLflow as JSON, saved inside the model)::

    {"clusterer": {...}, "classifier": {...}, "settings": {...},
     "actions": {action: {"instances", "relevant_effect_features", "relevant_effect_fraction",
                          "relevant_effect_groups", "relevant_entity_features",
                          "relevant_entity_groups", "n_classes", "classifier", "class_sizes",
                          "evaluation", "accuracy", "n_test", "confusion"}}}
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from affexp.tables import format_table

#: Relevant effect fractions the thesis reports (6.2.1), for the summary's comparison column.
THESIS_RELEVANT_EFFECT_FRACTION: dict[str, float] = {
    "move-forward": 0.1002, "turn-left": 0.0970, "turn-right": 0.0947, "lift": 0.1086, "drop": 0.1415,
}


def _groups(counts: Mapping[str, int]) -> str:
    return ",".join(f"{g}:{n}" for g, n in counts.items() if n) or "-"


def _sizes(sizes: list[int], show: int = 6) -> str:
    top = sorted(sizes, reverse=True)
    text = " ".join(str(s) for s in top[:show])
    return text + (f" +{len(top) - show}" if len(top) > show else "")


def summary_table(report: Mapping[str, Any]) -> str:
    """A fixed-width table, one row per action, to print at the end of a run."""
    head = ["action", "inst", "rel.effect", "thesis", "effect groups", "classes", "largest classes",
            "rel.entity", "accuracy"]
    rows = []
    for a, r in report["actions"].items():
        thesis = THESIS_RELEVANT_EFFECT_FRACTION.get(a)
        acc = r["accuracy"]
        rows.append([
            a, str(r["instances"]), f"{100 * r['relevant_effect_fraction']:.2f} %",
            f"{100 * thesis:.2f} %" if thesis is not None else "",
            _groups(r["relevant_effect_groups"]), str(r["n_classes"]), _sizes(r["class_sizes"]),
            str(r["relevant_entity_features"]),
            "n/a" if acc is None or (isinstance(acc, float) and math.isnan(acc)) else f"{100 * acc:.1f} % ({r['evaluation']})",
        ])
    clus = report.get("clusterer", {}).get("name", "?")
    clf = report.get("classifier", {}).get("name", "?")
    proto = report.get("settings", {}).get("prototype", "?")
    own = {a: r["classifier"] for a, r in report["actions"].items() if r.get("classifier") not in (None, clf)}
    if own:   # learn.action_classifiers
        clf += "; " + ", ".join(f"{a}: {name}" for a, name in own.items())
    title = f"learned affordances (clusterer={clus}, classifier={clf}, prototype={proto})"
    return format_table(head, rows, title=title)
