"""``results.jsonl``: one JSON object per scenario - a public, versioned format.

The fields and their meaning are documented in ``docs/results_format.md``; this module is
the one place that builds and checks them. A change that removes or renames a field, or
changes its meaning, must bump :data:`SCHEMA_VERSION`; adding a field does not.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import DataError
from affexp.execution.executor import ExecutionResult
from affexp.execution.outcomes import Outcome
from affexp.execution.scenarios import Scenario
from affexp.files import atomic_write_text
from affexp.stages.plan import plan_status
from affexp.types import GroundTruth, Plan

SCHEMA_VERSION = 1

#: Every line has these keys (values may be null where the format says so).
FIELDS: tuple[str, ...] = (
    "schema", "index", "name", "goal", "scene", "seed", "expect_plan", "meta",
    "plan_found", "plan", "predicted", "goal_distance", "nodes_expanded",
    "executed", "executed_actions", "monitor", "detections", "replans", "replan_plans", "stopped",
    "trajectory", "final_state", "success", "outcome", "without_replan", "timings",
)
#: Added to schema 1 later: written on every line now, absent from older files.
ADDED_FIELDS: tuple[str, ...] = ("plan_status", "plan_message", "looks")

#: A planned step "changes nothing" when every feature of its predicted effect stays below
#: this fraction of the feature's maximum change (the thesis' 2 % relevance threshold).
NOOP_FRACTION = 0.02


def noop_steps(plan: Plan, max_change: np.ndarray, fraction: float = NOOP_FRACTION) -> list[int]:
    """Indices of the plan's steps predicted to change nothing (see :data:`NOOP_FRACTION`)."""
    limit = fraction * np.asarray(max_change, dtype=np.float64)
    return [k for k, s in enumerate(plan.steps) if not (np.abs(np.asarray(s.predicted_effect)) > limit).any()]


def final_state(gt: GroundTruth, touched: bool) -> dict[str, Any]:
    """Robot pose, each object's shape, size and pose, what the crane holds, contact."""
    return {
        "robot": {"x": gt.robot_pose[0], "y": gt.robot_pose[1], "yaw": gt.robot_pose[2]},
        "objects": [{"shape": o.shape, "size": list(o.size), "position": list(o.position),
                     "yaw": o.yaw, "quaternion": list(o.quaternion)} for o in gt.objects],
        "held": gt.held,
        "touched": bool(touched),
        "unstable": bool(gt.unstable),
    }


def execution_fields(start: GroundTruth, execution: ExecutionResult | None,
                     outcome: Outcome | None) -> dict[str, Any]:
    """The fields that describe one execution (all empty when nothing was executed)."""
    if execution is None:
        return {"executed": False, "executed_actions": [], "monitor": [], "detections": [], "replans": 0,
                "replan_plans": [], "stopped": "", "trajectory": [list(start.robot_pose)],
                "final_state": final_state(start, False), "success": None, "outcome": None}
    ex = execution.execution
    return {
        "executed": True, "executed_actions": list(ex.actions), "monitor": execution.monitor,
        "detections": [x.to_dict() for x in execution.detections], "replans": execution.replans,
        "replan_plans": [{"found": p.found, "plan": p.actions, "predicted": [int(i) for i in p.effect_ids]}
                         for p in execution.plans[1:]],
        "stopped": execution.stopped, "trajectory": [list(p) for p in ex.poses],
        "final_state": final_state(ex.final, any(g.touched for g in ex.after)),
        "success": None if outcome is None else outcome.success,
        "outcome": None if outcome is None else outcome.to_dict(),
    }


def build_result(index: int, scenario: Scenario, goal: str, seed: int, plan: Plan, start: GroundTruth,
                 execution: ExecutionResult | None, outcome: Outcome | None, timings: Mapping[str, float],
                 without_replan: tuple[ExecutionResult, Outcome | None] | None = None,
                 max_change: np.ndarray | None = None, looks: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """One ``results.jsonl`` line (before JSON encoding).

    ``execution`` is the run as configured; with replanning on, ``without_replan`` is the
    thesis' run of the same plan without it (the same run when the monitor detected nothing).
    ``looks`` (``execute.look_around``): the turns made because no plan was found, which
    ``plan`` then starts with.
    """
    d: dict[str, Any] = {
        "schema": SCHEMA_VERSION, "index": index, "name": scenario.name, "goal": goal,
        "scene": scenario.scene.to_dict(), "seed": seed, "expect_plan": scenario.expect_plan,
        "meta": dict(scenario.meta),
        "plan_found": bool(plan.found), "plan": plan.actions, "predicted": [int(i) for i in plan.effect_ids],
        "goal_distance": plan.goal_distance, "nodes_expanded": int(plan.nodes_expanded),
        "noop_steps": [] if max_change is None else noop_steps(plan, max_change),
        "expanded_per_depth": [int(n) for n in plan.stats.get("expanded_per_depth", [])],
    }
    check = plan.stats.get("plan_check")
    if check:    # planner.min_agreement: the goal-satisfying plans the check turned down
        d["plans_checked"], d["plans_rejected"] = int(check["plans_checked"]), int(check["plans_rejected"])
        d["checks_spent"] = bool(check.get("spent", False))   # planner.max_plans_checked ended the search
    status = plan_status(plan)
    d["plan_status"], d["plan_message"] = status["status"], status["message"]
    d.update(execution_fields(start, execution, outcome))
    d["without_replan"] = None if without_replan is None else execution_fields(start, *without_replan)
    d["looks"] = None if looks is None else dict(looks)
    if looks and looks.get("stopped") and not d["stopped"]:
        d["stopped"] = looks["stopped"]   # physics went unstable while looking around
    d["timings"] = {k: float(v) for k, v in timings.items()}
    return _jsonable(d)


def _jsonable(v: Any) -> Any:
    """Plain JSON values: numpy scalars to Python, non-finite floats to null."""
    if isinstance(v, Mapping):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(float(v)) else None
    return v


def write_results(path: str | Path, results: Iterable[Mapping[str, Any]]) -> Path:
    """Write all lines to a temporary file, then rename it over ``path``."""
    path = Path(path)
    lines = [json.dumps(r, sort_keys=False, allow_nan=False) for r in results]
    atomic_write_text(path, "".join(line + "\n" for line in lines))
    os.chmod(path, 0o644)  # the temporary file was created private (0600); results are for sharing
    return path


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """Parse and check a ``results.jsonl``; a damaged or foreign file is a one-line DataError."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"results file {path} does not exist; run the execute stage first")
    out = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
        except ValueError:
            raise DataError(f"{path} line {n} is not JSON; the file is damaged, re-run the evaluation") from None
        check_result(d, f"{path} line {n}")
        out.append(d)
    return out


def check_result(d: Mapping[str, Any], where: str = "result") -> None:
    if not isinstance(d, Mapping):
        raise DataError(f"{where} is not a JSON object")
    missing = [k for k in FIELDS if k not in d]
    if missing:
        raise DataError(f"{where} lacks field(s) {missing}; was it written by another affexp version?")
    if d["schema"] != SCHEMA_VERSION:
        raise DataError(f"{where} has schema {d['schema']}, this affexp reads {SCHEMA_VERSION}")

