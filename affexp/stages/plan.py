"""The plan stage: a goal config and a planner config in, a Plan out.

The goal is read against the model's own feature layout, so a goal that names a feature
the model does not have fails before any search; the planner is built by its registered
name (``planner=bfs``, ``planner=best_first`` or a plugin's).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from affexp import registry
from affexp.errors import ConfigError
from affexp.features.layout import FeatureLayout
from affexp.planning.goals import Goal
from affexp.protocols import Predictor
from affexp.recording import Recorder
from affexp.tracking import Tracker
from affexp.types import Plan

#: An effect feature counts as changed by a plan above this fraction of its maximum
#: change (the thesis' 2 % relevance threshold).
CHANGED = 0.02


def plan(model: Predictor, entity: np.ndarray, goal_cfg: Mapping[str, Any], planner_cfg: Mapping[str, Any], *,
         recorder: Recorder | None = None, tracker: Tracker | None = None, macros: Any = None) -> Plan:
    """Plan from ``entity`` towards the goal ``goal_cfg`` with the planner ``planner_cfg``.

    ``model`` needs a ``layout`` (its :class:`FeatureLayout`) besides the Predictor
    methods. Metrics ``plan/found``, ``plan/depth``, ``plan/nodes_expanded``,
    ``plan/seconds`` and ``plan/goal_distance`` (NaN when none was found) go to ``tracker``.
    ``macros`` (learned macro-behaviours) or ``planner.macros`` add them as actions
    (:func:`affexp.sequences.macros.planner_with_macros`).
    """
    from affexp.sequences.macros import planner_with_macros

    model, planner_cfg = planner_with_macros(model, planner_cfg, macros)
    layout = getattr(model, "layout", None)
    if not isinstance(layout, FeatureLayout):
        raise ConfigError("the model has no feature layout (model.layout); it cannot read a goal's feature names")
    goal = Goal.from_config(goal_cfg, layout)
    strategy = registry.build("planner", planner_cfg)
    result = strategy.plan(model, np.asarray(entity, dtype=np.float64), goal, recorder=recorder)
    if tracker is not None:
        metrics = {"found": float(result.found), "depth": float(len(result.steps)),
                   "nodes_expanded": float(result.nodes_expanded), "seconds": result.seconds,
                   "budget_exhausted": float(bool(result.stats.get("truncated"))),
                   "goal_distance": result.goal_distance if result.found else None}
        tracker.log_metrics(metrics, prefix="plan/")
    return result


def plan_to_dict(plan: Plan, layout: FeatureLayout) -> dict[str, Any]:
    """A JSON-friendly summary of ``plan`` for results files.

    ``total_effect`` lists every non-scanner feature by name and ``scan_changed`` counts
    the scanner features the plan changes by more than 2 % of their maximum change (the
    full scan effect is too long for a summary). ``goal_distance`` is null when not found.
    ``status`` and ``message`` say how the search ended (:func:`plan_status`).
    """
    out: dict[str, Any] = {
        "found": plan.found,
        "depth": len(plan.steps),
        "actions": plan.actions,
        "effect_ids": plan.effect_ids,
        "goal_distance": plan.goal_distance if math.isfinite(plan.goal_distance) else None,
        "nodes_expanded": plan.nodes_expanded,
        "seconds": plan.seconds,
        **plan_status(plan),
    }
    if plan.total_effect is not None:
        total = np.asarray(plan.total_effect, dtype=np.float64)
        scan = layout.group_mask("scanner")
        out["total_effect"] = {layout.name(int(i)): float(total[i]) for i in np.flatnonzero(~scan)}
        out["scan_changed"] = int((np.abs(total[scan]) > CHANGED * layout.max_change[scan]).sum())
    for key in ("strategy", "expanded_per_depth", "model_calls", "plans_found", "truncated", "noops", "merged",
                "node_budget", "state_features"):
        if key in plan.stats:
            out[key] = plan.stats[key]
    return out


def plan_status(plan: Plan) -> dict[str, str]:
    """``{"status": ..., "message": ...}``: ``found``, ``no_plan`` (every plan up to the
    planner's depth was tried) or ``budget_exhausted`` (the node budget stopped the search,
    "budget exhausted after N nodes at depth d"), with the planner's one-line message. A
    planner that does not report them gets ``found``/``no_plan`` from ``plan.found``."""
    status = str(plan.stats.get("status") or ("found" if plan.found else "no_plan"))
    default = f"plan of {len(plan.steps)} actions" if plan.found else "no plan"
    return {"status": status, "message": str(plan.stats.get("message") or default)}
