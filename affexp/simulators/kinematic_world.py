"""The kinematic simulator's state: where the robot and the objects are.

A :class:`World` holds the scene's fixed facts (shapes, sizes, masses) and the dynamic
state the actions change (poses, the held object, the encoders). ``copy`` duplicates only
the dynamic part, which is what ``save_state`` needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from affexp.errors import ConfigError
from affexp.simulators.kinematic_geometry import (
    TOUCH, band_section, from_frame, rect_corners, rects_overlap, point_rect_distance, to_frame,
)
from affexp.simulators.spec import RobotSpec
from affexp.types import Scene, SceneObject


@dataclass
class World:
    shapes: tuple[str, ...]
    sizes: tuple[tuple[float, ...], ...]
    masses: np.ndarray
    positions: np.ndarray                    # (n, 3) centres
    yaws: np.ndarray                         # (n,) about +z; spheres keep 0
    robot: np.ndarray = field(default_factory=lambda: np.zeros(3))  # x, y, yaw
    held: int | None = None
    held_offset: np.ndarray = field(default_factory=lambda: np.zeros(4))  # x, y, z, yaw in the robot frame
    translation: float = 0.0
    rotation: float = 0.0
    touched: bool = False
    sim_time: float = 0.0

    def copy(self) -> "World":
        return replace(self, positions=self.positions.copy(), yaws=self.yaws.copy(), robot=self.robot.copy(),
                       held_offset=self.held_offset.copy())

    # ----------------------------------------------------------------- objects
    @property
    def n(self) -> int:
        return len(self.shapes)

    def free(self) -> list[int]:
        """Indices of the objects not hanging from the magnet."""
        return [i for i in range(self.n) if i != self.held]

    def half_xy(self, i: int) -> np.ndarray:
        s = self.sizes[i]
        return np.array([s[0] / 2, s[1] / 2]) if self.shapes[i] == "box" else np.array([s[0] / 2, s[0] / 2])

    def height(self, i: int) -> float:
        return self.sizes[i][2] if self.shapes[i] == "box" else self.sizes[i][0]

    def bottom(self, i: int) -> float:
        return float(self.positions[i, 2]) - self.height(i) / 2

    def top(self, i: int) -> float:
        return float(self.positions[i, 2]) + self.height(i) / 2

    def corners(self, i: int) -> np.ndarray:
        return rect_corners(self.positions[i, :2], self.half_xy(i), float(self.yaws[i]))

    def contains_xy(self, i: int, point: np.ndarray, margin: float = 0.0) -> bool:
        """Whether the object's footprint (shrunk by ``margin``) contains a floor point."""
        if self.shapes[i] == "sphere":
            return float(np.hypot(*(point - self.positions[i, :2]))) <= self.sizes[i][0] / 2 - margin
        local = to_frame(point[None], np.array([*self.positions[i, :2], self.yaws[i]]))[0]
        return bool(np.all(np.abs(local) <= self.half_xy(i) - margin))

    def footprint_radius(self, i: int) -> float:
        return float(np.hypot(*self.half_xy(i))) if self.shapes[i] == "box" else self.sizes[i][0] / 2

    # ------------------------------------------------------------------- robot
    def heading(self) -> np.ndarray:
        return np.array([math.cos(self.robot[2]), math.sin(self.robot[2])])

    def magnet_point(self, spec: RobotSpec) -> np.ndarray:
        """The magnet axis on the floor plane, in the world."""
        return self.robot[:2] + spec.magnet_x * self.heading()

    def attach(self, i: int) -> None:
        """Fix object ``i`` to the magnet where it is now (a fixed joint keeps the offset)."""
        xy = to_frame(self.positions[i, :2][None], self.robot)[0]
        self.held = i
        self.held_offset = np.array([xy[0], xy[1], self.positions[i, 2], self.yaws[i] - self.robot[2]])

    def carry_load(self) -> None:
        """Move the held object with the robot."""
        if self.held is None:
            return
        off = self.held_offset
        self.positions[self.held, :2] = from_frame(off[None, :2], self.robot)[0]
        self.positions[self.held, 2] = off[2]
        self.yaws[self.held] = self.robot[2] + off[3]

    def overlaps_body(self, i: int, spec: RobotSpec, robot: np.ndarray | None = None) -> bool:
        """Whether object ``i`` penetrates the robot body (at ``robot``, default: its pose)."""
        pose = self.robot if robot is None else robot
        if self.bottom(i) >= spec.height - TOUCH or self.top(i) <= TOUCH:
            return False
        half = np.array([spec.length / 2, spec.width / 2])
        if self.shapes[i] == "sphere":
            centre = to_frame(self.positions[i, :2][None], pose)[0]
            return point_rect_distance(centre, np.zeros(2), half, 0.0) < self.sizes[i][0] / 2 - TOUCH
        body = rect_corners(pose[:2], half, float(pose[2]))
        return rects_overlap(body, self.corners(i))

    def clear_of_front(self, i: int, spec: RobotSpec) -> None:
        """Shift a box lying across the body's front face forward until it clears it."""
        local = to_frame(self.corners(i), self.robot)
        section = band_section(local, spec.width / 2)
        if section is not None and self.overlaps_body(i, spec):
            self.positions[i, :2] += (spec.length / 2 - section[0]) * self.heading()


def _quiet_height(obj: SceneObject) -> float:
    return obj.height / 2 if obj.z is None else obj.z


def build_world(scene: Scene, spec: RobotSpec, world_half_size: float) -> World:
    """The world at reset, with the robot at the origin facing +x.

    Objects are checked first: each must lie inside the world and clear of the robot
    body; a ``crane_load`` (a box) hangs with its top at the raised magnet, centred under
    the magnet axis, moved forward if needed so that it clears the body's front face.
    """
    objects = list(scene.objects)
    for i, obj in enumerate(objects):
        where = f"object {i} ({obj.shape} at {list(obj.position)})"
        reach = max(abs(obj.position[0]), abs(obj.position[1])) + obj.footprint_radius
        if reach > world_half_size:
            raise ConfigError(f"{where} lies outside the world (|x|, |y| <= {world_half_size} m); "
                              f"move it or raise simulator.world_half_size")
        if _quiet_height(obj) - obj.height / 2 < -TOUCH:
            raise ConfigError(f"{where} reaches below the floor (z={obj.z}); "
                              f"raise its z to at least {obj.height / 2}")
    load = scene.crane_load
    if load is not None:
        if load.shape != "box":
            raise ConfigError(f"crane_load must be a box (the magnet cannot hold a {load.shape}); "
                              f"change its shape")
        if load.height > spec.magnet_raised_z:
            raise ConfigError(f"crane_load height {load.height} m exceeds magnet_raised_z "
                              f"{spec.magnet_raised_z} m; use a lower box")
        objects.append(load)
    world = World(
        shapes=tuple(o.shape for o in objects),
        sizes=tuple(tuple(o.size) for o in objects),
        masses=np.array([o.mass for o in objects], dtype=float),
        positions=np.array([[*o.position, _quiet_height(o)] for o in objects], dtype=float).reshape(-1, 3),
        yaws=np.array([o.yaw if o.shape == "box" else 0.0 for o in objects], dtype=float),
    )
    for i in range(len(scene.objects)):
        if world.overlaps_body(i, spec):
            obj = scene.objects[i]
            raise ConfigError(f"object {i} ({obj.shape} at {list(obj.position)}) overlaps the robot body at "
                              f"reset (|x| < {spec.length / 2}, |y| < {spec.width / 2}); move it away")
    if load is not None:
        i = len(objects) - 1
        world.positions[i] = [spec.magnet_x, 0.0, spec.magnet_raised_z - load.height / 2]
        world.yaws[i] = 0.0
        world.clear_of_front(i, spec)
        world.attach(i)
    return world
