"""What each action does in the kinematic world: rules, not dynamics.

The rules mimic the thesis' world (section 5.3) and the DART plugin qualitatively:
boxes block the robot, spheres roll away, the magnet lifts a box whose flat top is under
it, and a dropped load stacks on a box, falls off a sphere or lands on the floor. Every
rule is a deterministic function of the state; none uses randomness.

Simplifications, each chosen so that the outcome class is the one the physics would give:

* Only objects whose height range overlaps the body's ``(0, height)`` meet the body; the
  held load moves with the robot and meets nothing.
* ``move-forward``: the body sweeps the corridor ahead of its front face. The first box in
  it stops the robot at contact. A sphere whose centre is in the corridor is pushed and
  ends ``roll_distance`` ahead of the stopped front (or against the first box on its line);
  a sphere only clipped by a front corner is nudged sideways out of the corridor. Spheres
  do not push each other.
* ``turn-left``/``turn-right``: the body is rotated in steps of at most ``turn_step_deg``
  and stops at the last step that does not penetrate a box; spheres the turn reaches are
  pushed radially out of the turning circle (radius = half the body diagonal).
* ``lift`` picks the topmost object whose footprint holds the magnet axis; only a box
  whose top face holds it with ``lift_margin`` to spare, and whose top is below the raised
  magnet, is lifted (its horizontal offset to the magnet is kept, as by a fixed joint).
* ``drop`` puts the load on the topmost object under the magnet if that is a box whose
  top holds the load's centre, beside that object on the floor otherwise (a sphere, or a
  box the load would tip off), and on the floor under the magnet when nothing is there.
  A load that would land across the body's front face is moved forward to clear it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from affexp.errors import ConfigError
from affexp.simulators.kinematic_geometry import (
    TOUCH, band_section, point_rect_distance, rect_corners, rects_overlap, rot2, to_frame,
)
from affexp.simulators.kinematic_world import World
from affexp.simulators.raycast import Box, cast_rays
from affexp.simulators.spec import RobotSpec


@dataclass(frozen=True)
class Rules:
    roll_distance: float = 0.30
    lift_margin: float = 0.02
    gravity: float = 9.81
    turn_step_deg: float = 3.0

    def __post_init__(self) -> None:
        for name in ("roll_distance", "lift_margin"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"simulator.{name} must be >= 0, got {getattr(self, name)}")
        for name in ("gravity", "turn_step_deg"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"simulator.{name} must be positive, got {getattr(self, name)}")


def _meets_body(world: World, i: int, spec: RobotSpec) -> bool:
    return world.bottom(i) < spec.height - TOUCH and world.top(i) > TOUCH


def _free_path(world: World, i: int, direction: np.ndarray, blockers: list[int]) -> float:
    """How far sphere ``i`` can roll along ``direction`` before its front meets a box."""
    if not blockers:
        return math.inf
    r = world.sizes[i][0] / 2
    centre = world.positions[i]
    boxes = [Box.from_yaw(world.positions[j], world.sizes[j], float(world.yaws[j])) for j in blockers]
    d3 = np.array([direction[0], direction[1], 0.0])
    t = float(cast_rays(centre, d3[None], boxes=boxes, max_range=1e6, floor_z=None)[0])
    return max(0.0, t - r)


# ------------------------------------------------------------------ move-forward
def move_forward(world: World, spec: RobotSpec, rules: Rules) -> None:
    front, half_w = spec.length / 2, spec.width / 2
    heading = world.heading()
    stop = spec.forward_distance
    touched = False
    boxes = [i for i in world.free() if world.shapes[i] == "box" and _meets_body(world, i, spec)]
    for i in boxes:
        section = band_section(to_frame(world.corners(i), world.robot), half_w)
        if section is None or section[1] <= -front:       # beside or behind the robot
            continue
        gap = max(0.0, section[0] - front)
        if gap <= stop:
            stop, touched = gap, True

    # Spheres in the corridor: contact distance, and how far a pushed one could go.
    pushed: list[tuple[int, float, float, np.ndarray]] = []
    for i in world.free():
        if world.shapes[i] != "sphere" or not _meets_body(world, i, spec):
            continue
        r = world.sizes[i][0] / 2
        x, y = to_frame(world.positions[i, :2][None], world.robot)[0]
        lateral = abs(y) - half_w
        if lateral >= r or x <= front - r:
            continue
        reach = x - front - (r if lateral <= 0 else math.sqrt(r * r - lateral * lateral))
        limit = x + _free_path(world, i, heading, boxes) if lateral <= 0 else math.inf
        if lateral <= 0 and limit - r - front < stop:     # jammed against a box: it blocks the robot
            stop, touched = max(0.0, limit - r - front), True
        pushed.append((i, max(0.0, reach), limit, np.array([x, y])))

    for i, reach, limit, (x, y) in pushed:
        if reach > stop:
            continue
        touched = True
        r = world.sizes[i][0] / 2
        if abs(y) <= half_w:
            x = min(front + stop + r + rules.roll_distance, limit)
        else:
            y = math.copysign(half_w + r, y)
        world.positions[i, :2] = world.robot[:2] + rot2(float(world.robot[2])) @ np.array([x, y])
    world.robot[:2] += stop * heading
    world.translation += stop
    world.touched = touched
    world.carry_load()


# -------------------------------------------------------------------------- turns
def turn(world: World, spec: RobotSpec, rules: Rules, angle: float) -> None:
    half = np.array([spec.length / 2, spec.width / 2])
    radius = float(np.hypot(*half))
    near = [i for i in world.free() if _meets_body(world, i, spec)
            and float(np.hypot(*(world.positions[i, :2] - world.robot[:2]))) < radius + world.footprint_radius(i)]
    boxes = [i for i in near if world.shapes[i] == "box"]
    steps = max(1, math.ceil(abs(math.degrees(angle)) / rules.turn_step_deg))
    done = 0.0
    for k in range(1, steps + 1):
        trial = angle * k / steps
        body = rect_corners(world.robot[:2], half, float(world.robot[2]) + trial)
        if any(rects_overlap(body, world.corners(i)) for i in boxes):
            break
        done = trial
    touched = abs(done) < abs(angle)
    for i in near:
        if world.shapes[i] != "sphere":
            continue
        r = world.sizes[i][0] / 2
        offset = world.positions[i, :2] - world.robot[:2]
        dist = float(np.hypot(*offset))
        swept = any(point_rect_distance(world.positions[i, :2], world.robot[:2], half,
                                        float(world.robot[2]) + angle * k / steps) < r - TOUCH
                    for k in range(0, steps + 1) if abs(angle * k / steps) <= abs(done))
        if swept:
            direction = offset / dist if dist > 0 else world.heading()
            world.positions[i, :2] = world.robot[:2] + (radius + r) * direction
            touched = True
    world.robot[2] += done
    world.rotation += done
    world.touched = touched
    world.carry_load()


# --------------------------------------------------------------------------- crane
def _topmost_under(world: World, point: np.ndarray) -> int | None:
    under = [i for i in world.free() if world.contains_xy(i, point)]
    return max(under, key=world.top) if under else None


def lift(world: World, spec: RobotSpec, rules: Rules) -> None:
    world.touched = False
    if world.held is not None:
        return
    magnet = world.magnet_point(spec)
    i = _topmost_under(world, magnet)
    if i is None or world.shapes[i] != "box":
        return
    if not world.contains_xy(i, magnet, margin=rules.lift_margin) or world.top(i) > spec.magnet_raised_z:
        return
    world.positions[i, 2] = spec.magnet_raised_z - world.height(i) / 2
    world.attach(i)


def drop(world: World, spec: RobotSpec, rules: Rules) -> None:
    world.touched = False
    load = world.held
    if load is None:
        return
    support = _topmost_under(world, world.magnet_point(spec))   # before release: the load is not its own support
    world.held = None
    world.held_offset = np.zeros(4)
    centre = world.positions[load, :2].copy()
    if support is None:
        world.positions[load, 2] = world.height(load) / 2
    elif world.shapes[support] == "box" and world.contains_xy(support, centre):
        world.positions[load, 2] = world.top(support) + world.height(load) / 2
    else:
        # Falls off to the side of the support its centre is on (left when centred), far
        # enough that the two footprints' bounding circles no longer meet.
        side_axis = rot2(float(world.robot[2])) @ np.array([0.0, 1.0])
        along = float((centre - world.positions[support, :2]) @ side_axis)
        side = 1.0 if along >= 0 else -1.0
        shift = side * (world.footprint_radius(support) + world.footprint_radius(load)) - along
        world.positions[load, :2] = centre + shift * side_axis
        world.positions[load, 2] = world.height(load) / 2
    world.clear_of_front(load, spec)
