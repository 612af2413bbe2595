"""Did the goal really happen? Ground-truth success per goal, judged from the simulator.

The planner decides a goal is reached from the *model's* predictions; this module decides
it from the simulator's ground truth, so that a plan that looked fine but failed in the
world counts as a failure. Each goal file (``conf/goal/<name>.yaml``) carries a
``success:`` node; ``criterion`` picks one of :data:`CRITERIA` (default: the goal's own
name) and the other keys are that criterion's thresholds:

* ``advance`` - the robot really travelled a path of at least ``min_distance_travelled``
  metres (the thesis' goal is on the translation encoder, so a detour around a box -
  turn, forward, turn back - counts) and got at least ``min_forward_displacement`` metres
  along its start heading, its final heading is within ``max_heading_change_deg`` of the
  start one, and no ``move-forward`` was blocked (advanced less than ``blocked_fraction``
  of the nominal forward distance; a pushed sphere is not a block, only the robot's own
  progress counts).
* ``approach`` - at the end the nearest free object's footprint is at most
  ``max_object_gap`` metres from the middle of the robot's front face and its centre
  within ``max_bearing_deg`` of the heading.
* ``lift`` - ``holding: true``: the magnet holds an object whose shape is in ``shapes``
  (``holding: false`` asks for the opposite).
* ``stack`` - ``stacked: true``: a box rests on another box - its bottom face within
  ``z_tolerance`` of the lower box's top face, its centre over that face; a box still
  hanging from the magnet does not count (``stacked: false`` asks for the opposite).

Every criterion also fails when the physics went unstable during execution.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.simulators.spec import RobotSpec
from affexp.types import GroundTruth, ObjectState


@dataclass(frozen=True)
class Outcome:
    """A ground-truth verdict: ``success`` plus the measures it was decided from."""

    success: bool
    criterion: str
    measures: dict[str, Any] = field(default_factory=dict)
    reason: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"success": self.success, "criterion": self.criterion, "measures": dict(self.measures),
                "reason": self.reason}


@dataclass(frozen=True)
class Execution:
    """What a judge looks at: the ground truth before the first action and after each one."""

    start: GroundTruth
    actions: tuple[str, ...]
    after: tuple[GroundTruth, ...]

    def __post_init__(self) -> None:
        if len(self.actions) != len(self.after):
            raise ValueError(f"{len(self.actions)} actions but {len(self.after)} ground truths")

    @property
    def final(self) -> GroundTruth:
        return self.after[-1] if self.after else self.start

    @property
    def poses(self) -> list[tuple[float, float, float]]:
        return [self.start.robot_pose] + [g.robot_pose for g in self.after]

    @property
    def unstable(self) -> str:
        """The first instability reason, or ''."""
        for g in (self.start, *self.after):
            if g.unstable:
                return g.unstable_reason or "unstable physics"
        return ""


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _advance(c: Mapping[str, Any], ex: Execution, robot: RobotSpec) -> tuple[bool, dict[str, Any], str]:
    poses = np.asarray(ex.poses, dtype=float)
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T) if len(poses) > 1 else np.zeros(0)
    distance = float(steps.sum())
    heading = math.degrees(_wrap(poses[-1, 2] - poses[0, 2]))
    limit = float(c["blocked_fraction"]) * robot.forward_distance
    blocked = [i for i, (a, s) in enumerate(zip(ex.actions, steps)) if a == "move-forward" and s < limit]
    sx, sy, syaw = poses[0]
    forward = float((poses[-1, 0] - sx) * math.cos(syaw) + (poses[-1, 1] - sy) * math.sin(syaw))
    m = {"distance": distance, "forward": forward, "heading_change_deg": heading, "blocked": bool(blocked),
         "blocked_steps": blocked, "touched": any(g.touched for g in ex.after)}
    if blocked:
        return False, m, f"move-forward blocked at step(s) {blocked}"
    if distance < float(c["min_distance_travelled"]):
        return False, m, f"travelled {distance:.2f} m < {float(c['min_distance_travelled']):.2f} m"
    if forward < float(c["min_forward_displacement"]):
        return False, m, f"moved {forward:.2f} m forward < {float(c['min_forward_displacement']):.2f} m"
    if abs(heading) > float(c["max_heading_change_deg"]):
        return False, m, f"heading changed {heading:.1f} deg > {float(c['max_heading_change_deg']):.1f} deg"
    return True, m, ""


def surface_gap(point: tuple[float, float], obj: ObjectState) -> float:
    """Horizontal distance from ``point`` to the object's footprint (0 if inside)."""
    px, py = point[0] - obj.position[0], point[1] - obj.position[1]
    if obj.shape == "sphere":
        return max(0.0, math.hypot(px, py) - obj.size[0] / 2)
    yaw = obj.yaw
    lx = px * math.cos(yaw) + py * math.sin(yaw)
    ly = -px * math.sin(yaw) + py * math.cos(yaw)
    dx = max(0.0, abs(lx) - obj.size[0] / 2)
    dy = max(0.0, abs(ly) - obj.size[1] / 2)
    return math.hypot(dx, dy)


def _approach(c: Mapping[str, Any], ex: Execution, robot: RobotSpec) -> tuple[bool, dict[str, Any], str]:
    g = ex.final
    x, y, yaw = g.robot_pose
    front = (x + robot.length / 2 * math.cos(yaw), y + robot.length / 2 * math.sin(yaw))
    free = [(i, o) for i, o in enumerate(g.objects) if i != g.held]
    if not free:
        return False, {"distance": None, "bearing_deg": None, "object": None}, "no free object in the scene"
    gaps = [surface_gap(front, o) for _, o in free]
    k = int(np.argmin(gaps))
    i, o = free[k]
    bearing = math.degrees(_wrap(math.atan2(o.position[1] - y, o.position[0] - x) - yaw))
    m = {"distance": float(gaps[k]), "bearing_deg": bearing, "object": i}
    if gaps[k] > float(c["max_object_gap"]):
        return False, m, f"object {i} is {gaps[k]:.2f} m away > {float(c['max_object_gap']):.2f} m"
    if abs(bearing) > float(c["max_bearing_deg"]):
        return False, m, f"object {i} is at bearing {bearing:.1f} deg > {float(c['max_bearing_deg']):.1f} deg"
    return True, m, ""


def _lift(c: Mapping[str, Any], ex: Execution, robot: RobotSpec) -> tuple[bool, dict[str, Any], str]:
    g = ex.final
    shape = None if g.held is None else g.objects[g.held].shape
    m = {"held": g.held, "held_shape": shape}
    holds = shape in list(c["shapes"])
    if holds == bool(c["holding"]):
        return True, m, ""
    if holds:
        return False, m, f"the magnet holds a {shape}"
    return False, m, "the magnet holds nothing" if shape is None else f"the magnet holds a {shape}, not one of {list(c['shapes'])}"


def _bottom_top(o: ObjectState) -> tuple[float, float]:
    h = o.size[2] if o.shape == "box" else o.size[0]
    return o.position[2] - h / 2, o.position[2] + h / 2


def _stack(c: Mapping[str, Any], ex: Execution, robot: RobotSpec) -> tuple[bool, dict[str, Any], str]:
    g = ex.final
    tol = float(c["z_tolerance"])
    boxes = [(i, o) for i, o in enumerate(g.objects) if o.shape == "box" and i != g.held]
    best: dict[str, Any] = {"top": None, "bottom": None, "gap": None}
    for i, upper in boxes:
        for j, lower in boxes:
            if i == j:
                continue
            gap = _bottom_top(upper)[0] - _bottom_top(lower)[1]
            over = surface_gap((upper.position[0], upper.position[1]), lower) == 0.0
            if over and abs(gap) <= tol:
                best = {"top": i, "bottom": j, "gap": float(gap), "stacked": True}
                return bool(c["stacked"]), best, "" if c["stacked"] else f"box {i} rests on box {j}"
            if over and (best["gap"] is None or abs(gap) < abs(best["gap"])):
                best = {"top": i, "bottom": j, "gap": float(gap)}
    best["stacked"] = False
    return not c["stacked"], best, "no box rests on another box" if c["stacked"] else ""


#: Criterion name -> (judge, default thresholds). The defaults are used for keys a goal
#: file leaves out; the goal files state them explicitly anyway.
CRITERIA: dict[str, tuple[Callable[..., tuple[bool, dict[str, Any], str]], dict[str, Any]]] = {
    "advance": (_advance, {"min_distance_travelled": 0.0, "min_forward_displacement": 1.0,
                           "max_heading_change_deg": 10.0,
                           "blocked_fraction": 0.5}),
    "approach": (_approach, {"max_object_gap": 0.45, "max_bearing_deg": 25.0}),
    "lift": (_lift, {"holding": True, "shapes": ["box"]}),
    "stack": (_stack, {"stacked": True, "z_tolerance": 0.03}),
}


@dataclass(frozen=True)
class SuccessCriteria:
    """A goal's ``success:`` node, checked: ``criterion`` plus its complete thresholds."""

    criterion: str
    params: Mapping[str, Any]

    @classmethod
    def from_config(cls, node: Mapping[str, Any] | None, goal_name: str) -> "SuccessCriteria | None":
        """None when the goal has no ``success:`` node (its plans are then not judged)."""
        if node is None:
            return None
        d = dict(node)
        criterion = str(d.pop("criterion", goal_name))
        if criterion not in CRITERIA:
            raise ConfigError(f"goal {goal_name!r}: unknown success.criterion {criterion!r}; "
                              f"choose one of {', '.join(CRITERIA)}")
        defaults = CRITERIA[criterion][1]
        extra = set(d) - set(defaults)
        if extra:
            raise ConfigError(f"goal {goal_name!r}: unknown success key(s) {sorted(extra)} for criterion "
                              f"{criterion!r}; known: {sorted(defaults)}")
        return cls(criterion, {**defaults, **d})


def judge(criteria: SuccessCriteria, execution: Execution, robot: RobotSpec | None = None) -> Outcome:
    """The ground-truth verdict of ``criteria`` on one execution."""
    robot = robot or RobotSpec()
    fn = CRITERIA[criteria.criterion][0]
    ok, measures, reason = fn(criteria.params, execution, robot)
    unstable = execution.unstable
    if unstable:
        return Outcome(False, criteria.criterion, measures, f"physics unstable: {unstable}")
    return Outcome(bool(ok), criteria.criterion, measures, reason)
