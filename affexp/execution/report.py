"""Tables, summary metrics and figures of an evaluation, from ``results.jsonl`` lines.

Everything here reads only the result dictionaries (the public format), so a figure can be
redrawn from a results file without the model or the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from affexp.sequences.naming import is_macro
from affexp.simulators.behaviours import atomic, expand

#: One letter per action for compact plan labels (``lift`` is U for "up").
ACTION_LETTERS: dict[str, str] = {"move-forward": "F", "turn-left": "L", "turn-right": "R", "lift": "U", "drop": "D"}


def plan_code(actions: Sequence[str]) -> str:
    """``["turn-left", "move-forward"]`` -> ``"LF"``; a sequence behaviour in parentheses
    (``["turn-left+move-forward", "lift"]`` -> ``"(LF)U"``); unknown actions keep their name
    in brackets."""
    def code(a: str) -> str:
        parts = () if is_macro(a) else atomic(a)   # a macro keeps its name: it is no collected sequence
        return "(" + plan_code(parts) + ")" if len(parts) > 1 else ACTION_LETTERS.get(a, f"[{a}]")
    return "".join(code(a) for a in actions)


def atomic_length(actions: Sequence[str]) -> int:
    """How many atomic actions a plan runs (a sequence behaviour counts each of its actions)."""
    return len(expand(actions))


def failed(r: Mapping[str, Any]) -> bool:
    """An executed plan whose monitor detected a deviation or whose ground truth failed."""
    return bool(r.get("executed")) and (bool(r.get("detections")) or r.get("success") is False)


def _verdict(r: Mapping[str, Any]) -> str:
    if not r["plan_found"]:
        return "no plan" if r.get("expect_plan") is not False else "no plan (expected)"
    if r.get("success") is None:
        return "-"
    return "yes" if r["success"] else "no"


def format_results_table(results: Sequence[Mapping[str, Any]]) -> str:
    """A short text table: goal, scene, plan, monitor, success."""
    from affexp.tables import format_table

    rows = []
    for r in results:
        plan = " ".join(r["plan"]) if r["plan_found"] else "-"
        if r.get("plan_status") == "budget_exhausted":
            plan += f"  ({r.get('plan_message')})"
        looks = r.get("looks") or {}
        if not r["plan_found"] and looks.get("actions"):   # execute.look_around: the turns made all the same
            plan += f"  (looked: {' '.join(looks['actions'])})"
        if r.get("replans"):
            plan += f"  (+{r['replans']} replan{'s' if r['replans'] > 1 else ''})"
        mon = "-" if not r.get("executed") else ("failed" if r.get("detections") else "ok")
        rows.append((str(r["goal"]), str(r["name"]), plan, mon, _verdict(r)))
    return format_table(("goal", "scene", "plan", "monitor", "success"), rows)


def results_table(results: Sequence[Mapping[str, Any]]) -> dict[str, list[Any]]:
    """Columns for ``Tracker.log_table`` (one row per scenario)."""
    return {
        "name": [r["name"] for r in results],
        "goal": [r["goal"] for r in results],
        "plan_found": [r["plan_found"] for r in results],
        "plan_status": [r.get("plan_status") for r in results],
        "plan": [" ".join(r["plan"]) for r in results],
        "predicted": [" ".join(str(i) for i in r["predicted"]) for r in results],
        "monitor": [" ".join(r["monitor"]) for r in results],
        "replans": [r["replans"] for r in results],
        "success": [r["success"] for r in results],
        "expect_plan": [r["expect_plan"] for r in results],
        "reason": [(r.get("outcome") or {}).get("reason", "") for r in results],
    }


def _rate(values: list[bool]) -> float:
    return sum(values) / len(values) if values else math.nan


def summary_metrics(results: Sequence[Mapping[str, Any]]) -> dict[str, float]:
    """Per goal (and ``all``): plan-found rate, searches stopped by the node budget,
    ground-truth success rate of executed plans, monitor detections (and how they compare
    with the ground truth), replans; with replanning, the success rate without it too."""
    groups: dict[str, list[Mapping[str, Any]]] = {"all": list(results)}
    for r in results:
        groups.setdefault(str(r["goal"]), []).append(r)
    out: dict[str, float] = {}
    for goal, rs in groups.items():
        judged = [r for r in rs if r.get("executed") and r.get("success") is not None]
        executed = [r for r in rs if r.get("executed")]
        m = {
            "scenarios": float(len(rs)),
            "plan_found_rate": _rate([r["plan_found"] for r in rs]),
            "executed": float(len(executed)),
            "success_rate": _rate([bool(r["success"]) for r in judged]),
            # Over every scenario meant to be solvable, a scenario without a plan counting as
            # not reached: what experiment=tune maximises (success_rate ignores unplanned ones).
            "goal_reached_rate": _rate([r.get("success") is True for r in rs if r.get("expect_plan") is not False]),
            "monitor_detections": float(sum(bool(r.get("detections")) for r in executed)),
            "detection_rate": _rate([bool(r.get("detections")) for r in executed]),
            "replans": float(sum(int(r.get("replans") or 0) for r in rs)),
            "plan_budget_exhausted": float(sum(r.get("plan_status") == "budget_exhausted" for r in rs)),
        }
        # The monitor against the ground truth (of the thesis' run, without replanning):
        # detections of real failures, detections of plans that succeeded anyway, and
        # failures it did not see.
        runs = [r.get("without_replan") or r for r in judged]
        m["monitor_true_alarms"] = float(sum(bool(x["detections"]) and not x["success"] for x in runs))
        m["monitor_false_alarms"] = float(sum(bool(x["detections"]) and bool(x["success"]) for x in runs))
        m["monitor_missed"] = float(sum(not x["detections"] and not x["success"] for x in runs))
        # Always present (NaN when no scenario states an expectation / without replanning),
        # so that every run has the same metric names.
        expected = [r for r in rs if r.get("expect_plan") is not None]
        m["plan_expectation_rate"] = _rate([r["plan_found"] == r["expect_plan"] for r in expected])
        base = [r["without_replan"] for r in judged if r.get("without_replan")]
        m["success_rate_without_replan"] = _rate([bool(b["success"]) for b in base])
        out.update({f"{goal}/{k}": v for k, v in m.items()})
    return out


def step_metrics(results: Sequence[Mapping[str, Any]]) -> dict[str, dict[int, float]]:
    """Sequences as MLflow steps: per scenario index (``scenario/success``, ``scenario/nodes_expanded``,
    ...; NaN where a value does not exist) and, per goal and ``all``, the nodes expanded at each
    search depth (``<goal>/nodes_expanded_per_depth``)."""
    nan = math.nan
    out: dict[str, dict[int, float]] = {}
    for r in results:
        i = int(r["index"])
        found = bool(r["plan_found"])
        values = {
            "plan_found": float(found),
            "plan_length": float(atomic_length(r.get("plan") or [])) if found else nan,
            "nodes_expanded": float(r.get("nodes_expanded") or 0),
            "goal_distance": r["goal_distance"] if found and r.get("goal_distance") is not None else nan,
            "executed": float(bool(r.get("executed"))),
            "success": nan if r.get("success") is None else float(bool(r["success"])),
            "detections": float(len(r.get("detections") or [])) if r.get("executed") else nan,
            "replans": float(r.get("replans") or 0),
            "plan_seconds": float((r.get("timings") or {}).get("plan_s", nan)),
        }
        for k, v in values.items():
            out.setdefault(f"scenario/{k}", {})[i] = v
    for goal in ["all", *dict.fromkeys(str(r["goal"]) for r in results)]:
        per_depth: dict[int, float] = {}
        for r in results:
            if goal in ("all", str(r["goal"])):
                for d, n in enumerate(r.get("expanded_per_depth") or []):
                    per_depth[d] = per_depth.get(d, 0.0) + float(n)
        if per_depth:
            out[f"{goal}/nodes_expanded_per_depth"] = per_depth
    return out


# --------------------------------------------------------------------- figures
def _draw_box(ax: Any, x: float, y: float, yaw: float, lx: float, ly: float, **kw: Any) -> None:
    import numpy as np

    c, s = math.cos(yaw), math.sin(yaw)
    corners = np.array([[lx, ly], [-lx, ly], [-lx, -ly], [lx, -ly], [lx, ly]]) / 2
    pts = corners @ np.array([[c, s], [-s, c]]) + (x, y)
    # plotted with x forward pointing up and +y (left) to the left
    ax.plot(-pts[:, 1], pts[:, 0], **kw)


def _draw_object(ax: Any, o: Mapping[str, Any], **kw: Any) -> None:
    import matplotlib.patches as mpatches

    x, y = o["position"][0], o["position"][1]
    if o["shape"] == "sphere":
        ax.add_patch(mpatches.Circle((-y, x), o["size"][0] / 2, fill=False, **kw))
    else:
        _draw_box(ax, x, y, float(o.get("yaw", 0.0)), o["size"][0], o["size"][1], **kw)


def scenarios_figure(results: Sequence[Mapping[str, Any]], robot_size: tuple[float, float] = (0.45, 0.33),
                     cols: int = 3, magnet_x: float = 0.325) -> Any:
    """Top-down sketch per scenario: start objects (a load on the crane in orange, at the
    magnet), robot path, end pose and objects (dashed), plan and verdict."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = max(1, len(results))
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.4 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    for ax, r in zip(axes.ravel(), results):
        _draw_box(ax, 0.0, 0.0, 0.0, *robot_size, color="0.6", lw=1)
        for o in r["scene"]["objects"]:
            _draw_object(ax, o, color="tab:red", lw=1.2)
        if r["scene"].get("crane_load"):
            _draw_object(ax, {**r["scene"]["crane_load"], "position": [magnet_x, 0.0]}, color="tab:orange", lw=1.2)
        path = r.get("trajectory") or []
        if len(path) > 1:
            ax.plot([-p[1] for p in path], [p[0] for p in path], "-o", color="tab:blue", ms=2, lw=1)
        fs = r["final_state"]
        if r.get("executed"):
            rb = fs["robot"]
            _draw_box(ax, rb["x"], rb["y"], rb["yaw"], *robot_size, color="tab:blue", lw=1)
            for i, o in enumerate(fs["objects"]):
                _draw_object(ax, o, color="tab:orange" if fs.get("held") == i else "tab:red", lw=0.8, ls="--")
        ax.set_aspect("equal")
        ax.set_xlim(-1.2, 1.2)
        ax.set_ylim(-0.5, 1.9)
        ax.tick_params(labelsize=6)
        label = f"{plan_code(r['plan']) or '(empty plan)'}  success: {_verdict(r)}" if r["plan_found"] else _verdict(r)
        ax.set_title(f"{r['name']}\n{label}", fontsize=7)
    fig.suptitle("plans and executions (x forward up; dashed: objects at the end)", fontsize=8)
    fig.tight_layout()
    return fig


def is_grid(results: Sequence[Mapping[str, Any]]) -> bool:
    return bool(results) and all({"row", "col", "x", "y"} <= set(r.get("meta") or {}) for r in results)


def grid_figure(results: Sequence[Mapping[str, Any]], robot_size: tuple[float, float] = (0.45, 0.33)) -> Any:
    """The thesis' figure 7.4: the best plan per cube position, failed executions circled.

    Each cell shows the number of its plan in the legend on the right (plans numbered by
    how often they occur); a cell with no plan shows a dash. A red circle marks a cell
    whose monitor detected a failure (the thesis' circles), a dashed orange circle one
    whose ground truth failed without a detection.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.patches as mpatches
    import matplotlib.pyplot as plt

    codes = [plan_code(r["plan"]) for r in results if r["plan_found"]]
    order = sorted(set(codes), key=lambda c: (-codes.count(c), len(c), c))
    number = {c: i + 1 for i, c in enumerate(order)}
    fig, (ax, lg) = plt.subplots(1, 2, figsize=(9, 6), gridspec_kw={"width_ratios": [3, 1]})
    _draw_box(ax, 0.0, 0.0, 0.0, *robot_size, color="0.4", lw=1.5)
    xs = [r["meta"]["x"] for r in results]
    ys = [r["meta"]["y"] for r in results]
    spacing = min((abs(a - b) for a in xs for b in xs if a != b), default=0.1)
    for r in results:
        x, y = r["meta"]["x"], r["meta"]["y"]
        label = str(number[plan_code(r["plan"])]) if r["plan_found"] else "-"
        ax.text(-y, x, label, ha="center", va="center", fontsize=8)
        if r.get("executed") and r.get("detections"):
            ax.add_patch(mpatches.Circle((-y, x), 0.42 * spacing, fill=False, color="tab:red", lw=1.2))
        elif failed(r):
            ax.add_patch(mpatches.Circle((-y, x), 0.42 * spacing, fill=False, color="tab:orange", lw=1.2, ls="--"))
    ax.set_xlim(-max(ys) - spacing, -min(ys) + spacing)
    ax.set_ylim(-robot_size[0] / 2 - 0.05, max(xs) + spacing)
    ax.set_aspect("equal")
    ax.set_xlabel("y (m, left of the robot is left)")
    ax.set_ylabel("x (m, ahead of the robot)")
    ax.set_xticks(sorted({-y for y in ys}))
    ax.set_xticklabels([f"{-t:+.2f}" for t in sorted({-y for y in ys})], fontsize=6, rotation=90)
    ax.set_yticks(sorted(set(xs)))
    ax.tick_params(labelsize=6)
    n_failed = sum(failed(r) for r in results)
    ax.set_title(f"best plan per cube position ({n_failed} of {len(results)} circled: execution failed)", fontsize=9)
    lg.axis("off")
    lines = [f"{number[c]:>2}: {' '.join(c)}" for c in order] + [
        "", "F forward, L/R turn,", "U lift, D drop", "", "red circle: monitor", "detected a failure;",
        "dashed: ground truth", "failed undetected"]
    lg.text(0.0, 1.0, "\n".join(lines), va="top", family="monospace", fontsize=8, transform=lg.transAxes)
    fig.tight_layout()
    return fig
