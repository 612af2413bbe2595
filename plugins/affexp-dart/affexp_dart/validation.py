"""Refusing scenes that cannot be built: overlaps, objects outside the world, bad loads.

Overlap is tested on solids described by a height interval and a floor footprint (an
oriented rectangle or a circle), which is exact for upright boxes and conservative for
spheres. Touching is allowed (a box stacked on another one touches it), interpenetration
is not: the physics would fling the objects apart on the first step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from affexp.errors import ConfigError
from affexp.simulators.spec import RobotSpec
from affexp.types import Scene, SceneObject

_TOUCH = 1e-6   # metres of overlap still counted as touching


@dataclass(frozen=True)
class Solid:
    name: str
    z_low: float
    z_high: float
    center: tuple[float, float]
    half: tuple[float, float] | None   # rectangle half extents, or None for a circle
    yaw: float = 0.0
    radius: float = 0.0

    def corners(self) -> np.ndarray:
        assert self.half is not None
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.half
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + np.asarray(self.center)


def _rect_rect(a: Solid, b: Solid) -> bool:
    ca, cb = a.corners(), b.corners()
    for poly in (a, b):
        for ang in (poly.yaw, poly.yaw + math.pi / 2):
            axis = np.array([math.cos(ang), math.sin(ang)])
            pa, pb = ca @ axis, cb @ axis
            if pa.max() <= pb.min() + _TOUCH or pb.max() <= pa.min() + _TOUCH:
                return False
    return True


def _circle_rect(circle: Solid, rect: Solid) -> bool:
    assert rect.half is not None
    c, s = math.cos(rect.yaw), math.sin(rect.yaw)
    dx, dy = circle.center[0] - rect.center[0], circle.center[1] - rect.center[1]
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    qx = max(abs(lx) - rect.half[0], 0.0)
    qy = max(abs(ly) - rect.half[1], 0.0)
    return math.hypot(qx, qy) < circle.radius - _TOUCH


def overlap(a: Solid, b: Solid) -> bool:
    if min(a.z_high, b.z_high) - max(a.z_low, b.z_low) <= _TOUCH:
        return False
    if a.half is None and b.half is None:
        return math.dist(a.center, b.center) < a.radius + b.radius - _TOUCH
    if a.half is None:
        return _circle_rect(a, b)
    if b.half is None:
        return _circle_rect(b, a)
    return _rect_rect(a, b)


def solid_of(obj: SceneObject, name: str, center_z: float) -> Solid:
    h = obj.height / 2
    if obj.shape == "sphere":
        return Solid(name, center_z - h, center_z + h, obj.position, None, radius=obj.size[0] / 2)
    return Solid(name, center_z - h, center_z + h, obj.position, (obj.size[0] / 2, obj.size[1] / 2), obj.yaw)


def load_center(load: SceneObject, robot: RobotSpec) -> tuple[float, float, float]:
    """Where a ``crane_load`` hangs: centred under the raised magnet, touching it."""
    return (robot.magnet_x, 0.0, robot.magnet_raised_z - load.height / 2)


def validate_scene(scene: Scene, robot: RobotSpec, world_half_extent: float,
                   magnet_size: tuple[float, float, float]) -> None:
    """Raise :class:`ConfigError` (one line) if ``scene`` cannot be built as given."""
    body = Solid("the robot", 0.0, robot.height, (0.0, 0.0), (robot.length / 2, robot.width / 2))
    magnet = Solid("the raised magnet", robot.magnet_raised_z, robot.magnet_raised_z + magnet_size[2],
                   (robot.magnet_x, 0.0), (magnet_size[0] / 2, magnet_size[1] / 2))
    solids = []
    for i, obj in enumerate(scene.objects):
        z = obj.height / 2 if obj.z is None else obj.z
        if z - obj.height / 2 < -_TOUCH:
            raise ConfigError(f"object {i} ({obj.shape}) reaches below the floor: its z {z} is under half its height "
                              f"{obj.height / 2}; raise z or leave it out to rest on the floor")
        reach = max(abs(obj.position[0]), abs(obj.position[1])) + obj.footprint_radius
        if reach > world_half_extent:
            raise ConfigError(f"object {i} ({obj.shape}) at {list(obj.position)} is outside the world "
                              f"(+-{world_half_extent} m); move it or raise physics.world_half_extent")
        solids.append(solid_of(obj, f"object {i} ({obj.shape})", z))
    if scene.crane_load is not None:
        load = scene.crane_load
        if load.shape != "box":
            raise ConfigError(f"crane_load must be a box (the magnet holds flat tops only), got a {load.shape}")
        cx, cy, cz = load_center(load, robot)
        if cz - load.height / 2 < 0:
            raise ConfigError(f"crane_load is {load.height} m tall but the raised magnet is only "
                              f"{robot.magnet_raised_z} m above the floor; use a lower box")
        hanging = solid_of(SceneObject("box", load.size, (cx, cy), load.yaw, load.mass), "crane_load", cz)
        if overlap(hanging, body):
            raise ConfigError(f"crane_load of size {list(load.size)} would overlap the robot's body; its x extent "
                              f"must stay ahead of the front face ({robot.magnet_ahead} m from the magnet's axis)")
        solids.append(hanging)
    for s in solids:
        if s.name != "crane_load" and overlap(s, body):
            raise ConfigError(f"{s.name} at {list(s.center)} overlaps the robot (its body spans "
                              f"+-{robot.length / 2} x +-{robot.width / 2} m around the origin); move it")
        if s.name != "crane_load" and overlap(s, magnet):
            raise ConfigError(f"{s.name} at {list(s.center)} reaches up into the raised magnet "
                              f"({robot.magnet_raised_z} m above the floor); make it lower or move it")
    for i, a in enumerate(solids):
        for b in solids[i + 1:]:
            if overlap(a, b):
                raise ConfigError(f"{a.name} and {b.name} overlap; move one of them or stack it with z")
