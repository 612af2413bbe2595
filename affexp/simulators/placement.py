"""Nominal robot poses and object placement relative to the robot (no physics).

Where the robot would be after a sequence of actions if each did exactly what it nominally
does (``move-forward`` 0.40 m ahead, a turn 45 deg in place, crane actions stay put), and
where an object must stand for the magnet to find it. The scene benchmark builds solvable
scenes from witness plans with these (and then runs the plans in the simulator to check
they really work, so the formulas only have to be close); the ``coverage`` setting sampler
puts objects where one action brings them under the magnet.

Poses are ``(x, y, yaw)`` in the world frame of the start (robot at the origin facing +x).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from affexp.simulators.kinematic_geometry import point_rect_distance
from affexp.simulators.spec import RobotSpec
from affexp.types import SceneObject

Pose = tuple[float, float, float]

START: Pose = (0.0, 0.0, 0.0)


def step(pose: Pose, action: str, robot: RobotSpec) -> Pose:
    """The nominal pose after one action."""
    x, y, yaw = pose
    if action == "move-forward":
        d = robot.forward_distance
        return (x + d * math.cos(yaw), y + d * math.sin(yaw), yaw)
    if action == "turn-left":
        return (x, y, yaw + robot.turn_angle)
    if action == "turn-right":
        return (x, y, yaw - robot.turn_angle)
    return pose


def poses(actions: Sequence[str], robot: RobotSpec, start: Pose = START) -> list[Pose]:
    """The start pose and the nominal pose after each action (``len(actions) + 1`` poses)."""
    out = [start]
    for a in actions:
        out.append(step(out[-1], a, robot))
    return out


def ahead(pose: Pose, distance: float, lateral: float = 0.0) -> tuple[float, float]:
    """The world point ``distance`` ahead of the pose's centre and ``lateral`` to its left."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    return (x + distance * c - lateral * s, y + distance * s + lateral * c)


def magnet_point(pose: Pose, robot: RobotSpec) -> tuple[float, float]:
    """Where the magnet's axis meets the floor at ``pose``."""
    return ahead(pose, robot.magnet_x)


def swept_points(actions: Sequence[str], robot: RobotSpec, spacing: float = 0.05) -> np.ndarray:
    """Points along the body centre's nominal path (``K x 2``), for keeping objects off it."""
    ps = poses(actions, robot)
    pts = [ps[0][:2]]
    for a, b in zip(ps, ps[1:]):
        n = max(1, int(math.ceil(math.dist(a[:2], b[:2]) / spacing)))
        pts.extend((a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t) for t in np.linspace(0, 1, n + 1)[1:])
    return np.asarray(pts, dtype=float)


def clearance(obj: SceneObject, points: np.ndarray) -> float:
    """Smallest horizontal distance from the object's footprint circle to any of ``points``."""
    d = np.hypot(points[:, 0] - obj.position[0], points[:, 1] - obj.position[1])
    return float(d.min() - obj.footprint_radius)


def footprints_apart(a: SceneObject, b: SceneObject, gap: float) -> bool:
    """Whether two objects' footprint circles are at least ``gap`` apart."""
    return math.dist(a.position, b.position) >= a.footprint_radius + b.footprint_radius + gap


def under_magnet(pose: Pose, robot: RobotSpec, half_extent: float, along: float = 0.0,
                 lateral: float = 0.0, min_centre: float = 0.0) -> tuple[float, float]:
    """Centre of an object right under the magnet at ``pose`` whose extent along the heading
    is ``half_extent``: on the magnet axis, or further out until its near side clears the
    body's front face by 1 cm (an object that overlapped the body could not be there), and
    at least ``min_centre`` ahead of the pose's centre (:func:`clear_of_circle`);
    ``along``/``lateral`` shift it (metres, ahead/left)."""
    centre = max(robot.magnet_x, robot.length / 2 + half_extent + 0.01, min_centre) + along
    return ahead(pose, centre, lateral)


def clear_of_circle(radius: float, half_x: float, half_y: float | None = None, yaw: float = 0.0,
                    step: float = 0.001) -> float:
    """The smallest distance ahead of a pose's centre at which an object centred on the
    heading keeps all of its footprint at least ``radius`` from that centre: a sphere of
    radius ``half_x`` (``half_y`` None), or a box of half sizes ``half_x x half_y`` turned
    by ``yaw`` relative to the heading (its nearest corner or face, to ``step``)."""
    if half_y is None:
        return radius + half_x
    origin, half = np.zeros(2), np.array([half_x, half_y])
    centre = radius
    while point_rect_distance(origin, np.array([centre, 0.0]), half, yaw) < radius:
        centre += step
    return centre


def half_extent(size_x: float, size_y: float, yaw: float) -> float:
    """Half the extent, along the heading, of a box of footprint ``size_x x size_y``
    turned by ``yaw`` relative to it."""
    return 0.5 * (size_x * abs(math.cos(yaw)) + size_y * abs(math.sin(yaw)))


def body_radius(robot: RobotSpec) -> float:
    """Half the body diagonal: what a turn in place sweeps."""
    return 0.5 * math.hypot(robot.length, robot.width)
