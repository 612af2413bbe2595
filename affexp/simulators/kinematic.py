"""``simulator=kinematic``: a tiny pure-numpy world for fast tests and quick studies.

There are no dynamics: each action's outcome comes from a rule (see
:mod:`affexp.simulators.kinematic_rules`) that mimics the thesis' world qualitatively and
deterministically, and the scanner is the analytic ray caster of
:mod:`affexp.simulators.raycast`, so that a whole collection takes seconds. Geometry
(robot body, crane, scanner) comes from the shared specs in :mod:`affexp.simulators.spec`.

The scanner sees the floor and every object, the held load included, but not the robot
itself (its own body, crane arm and magnet). In ground truth, objects come in the scene's
order, followed by the ``crane_load`` when the scene has one.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.recording import Recorder
from affexp.simulators.kinematic_rules import Rules, drop, lift, move_forward, turn
from affexp.simulators.kinematic_world import World, build_world
from affexp.simulators.raycast import Box, Sphere, cast_rays
from affexp.simulators.spec import RobotSpec, ScannerSpec
from affexp.types import ACTIONS, GroundTruth, Observation, ObjectState, Scene

#: Noisy ranges are kept at least this far from the scanner (ranges lie in (0, max_range]).
_MIN_RANGE = 1e-3


@dataclass(frozen=True)
class KinematicState:
    """A snapshot from :meth:`KinematicSimulator.save_state` (the world and the noise stream)."""

    scene_key: str
    world: World
    rng_state: dict[str, Any]


class KinematicSimulator:
    """The Simulator protocol over rule-based outcomes and analytic ray casting.

    ``scanner`` and ``robot`` are :class:`ScannerSpec` / :class:`RobotSpec` fields;
    ``roll_distance`` is how far ahead of the stopped robot a pushed sphere ends,
    ``lift_margin`` how far inside a box's top face the magnet axis must be to lift it,
    ``turn_step_deg`` the resolution at which turns are checked against boxes,
    ``world_half_size`` bounds the world (objects outside it are a config error at reset
    and an unstable outcome after an action), ``action_seconds`` advances ``sim_time``.
    """

    actions: tuple[str, ...] = ACTIONS

    def __init__(
        self,
        scanner: dict[str, Any] | None = None,
        robot: dict[str, Any] | None = None,
        roll_distance: float = 0.30,
        lift_margin: float = 0.02,
        turn_step_deg: float = 3.0,
        gravity: float = 9.81,
        world_half_size: float = 3.0,
        action_seconds: float = 1.0,
    ) -> None:
        self.scanner = scanner
        self.robot = robot
        self.roll_distance = roll_distance
        self.lift_margin = lift_margin
        self.turn_step_deg = turn_step_deg
        self.gravity = gravity
        self.world_half_size = world_half_size
        self.action_seconds = action_seconds
        self._scanner = ScannerSpec.from_config(scanner)
        self._robot = RobotSpec.from_config(robot)
        self._rules = Rules(roll_distance=roll_distance, lift_margin=lift_margin, gravity=gravity,
                            turn_step_deg=turn_step_deg)
        if not world_half_size > 0:
            raise ConfigError(f"simulator.world_half_size must be positive, got {world_half_size}")
        if not action_seconds > 0:
            raise ConfigError(f"simulator.action_seconds must be positive, got {action_seconds}")
        self._directions = self._scanner.directions()
        self._elevation = self._scanner.elevation
        self._azimuth = self._scanner.azimuth
        self._recorder = Recorder.disabled()
        self._world: World | None = None
        self._scene_key = ""
        self._rng = np.random.default_rng(0)

    # ------------------------------------------------------------------ protocol
    def reset(self, scene: Scene, seed: int = 0) -> GroundTruth:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
        self._world = build_world(scene, self._robot, self.world_half_size)
        self._scene_key = scene.to_json()
        self._rng = np.random.default_rng(seed)
        gt = self.ground_truth()
        self._record(gt)
        return gt

    def observe(self) -> Observation:
        world = self._require_world()
        c, s = math.cos(world.robot[2]), math.sin(world.robot[2])
        ox, oy, oz = self._scanner.origin
        origin = np.array([world.robot[0] + c * ox - s * oy, world.robot[1] + s * ox + c * oy, oz])
        d = self._directions
        dirs = np.stack([c * d[..., 0] - s * d[..., 1], s * d[..., 0] + c * d[..., 1], d[..., 2]], axis=-1)
        boxes, spheres = self._primitives(world)
        max_range = self._scanner.max_range
        ranges = cast_rays(origin, dirs, boxes, spheres, max_range=max_range, floor_z=0.0)
        # One draw per ray whatever the scene, so the noise stream does not depend on it.
        noise = self._rng.normal(0.0, 1.0, size=ranges.shape) * self._scanner.noise_sigma
        hit = ranges < max_range
        ranges = np.where(hit, np.clip(ranges + noise, _MIN_RANGE, max_range), max_range)
        tension = 0.0 if world.held is None else float(world.masses[world.held]) * self.gravity
        obs = Observation(
            ranges=ranges, elevation=self._elevation.copy(), azimuth=self._azimuth.copy(), max_range=max_range,
            translation=float(world.translation), rotation=float(world.rotation), tension=tension,
            scanner_origin=self._scanner.origin,
        )
        self._recorder.log_observation(obs)
        return obs

    def act(self, action: str) -> GroundTruth:
        world = self._require_world()
        if action == "move-forward":
            move_forward(world, self._robot, self._rules)
        elif action == "turn-left":
            turn(world, self._robot, self._rules, self._robot.turn_angle)
        elif action == "turn-right":
            turn(world, self._robot, self._rules, -self._robot.turn_angle)
        elif action == "lift":
            lift(world, self._robot, self._rules)
        elif action == "drop":
            drop(world, self._robot, self._rules)
        else:
            raise ConfigError(f"unknown action {action!r}; choose one of {', '.join(self.actions)}")
        world.sim_time += self.action_seconds
        gt = self.ground_truth()
        self._record(gt)
        return gt

    def ground_truth(self) -> GroundTruth:
        world = self._require_world()
        objects = tuple(
            ObjectState(shape=world.shapes[i], size=world.sizes[i],
                        position=tuple(float(v) for v in world.positions[i]),
                        quaternion=(math.cos(world.yaws[i] / 2), 0.0, 0.0, math.sin(world.yaws[i] / 2)))
            for i in range(world.n)
        )
        reason = self._instability(world)
        return GroundTruth(
            robot_pose=(float(world.robot[0]), float(world.robot[1]), float(world.robot[2])),
            objects=objects, held=world.held, touched=world.touched, unstable=bool(reason),
            unstable_reason=reason, sim_time=float(world.sim_time),
        )

    def save_state(self) -> KinematicState:
        world = self._require_world()
        return KinematicState(self._scene_key, world.copy(), copy.deepcopy(self._rng.bit_generator.state))

    def restore_state(self, state: KinematicState) -> None:
        self._require_world()
        if not isinstance(state, KinematicState):
            raise ConfigError(f"restore_state needs a state from KinematicSimulator.save_state, "
                              f"got {type(state).__name__}")
        if state.scene_key != self._scene_key:
            raise ConfigError("this state was saved in another scene; reset() to that scene before restoring it")
        self._world = state.world.copy()
        self._rng.bit_generator.state = copy.deepcopy(state.rng_state)

    def set_recorder(self, recorder: Recorder | None) -> None:
        self._recorder = recorder if recorder is not None else Recorder.disabled()

    def close(self) -> None:
        self._recorder = Recorder.disabled()
        self._world = None

    # ------------------------------------------------------------------ helpers
    def _require_world(self) -> World:
        if self._world is None:
            raise ConfigError("the kinematic simulator has no scene; call reset(scene) first")
        return self._world

    @staticmethod
    def _primitives(world: World) -> tuple[list[Box], list[Sphere]]:
        boxes = [Box.from_yaw(world.positions[i], world.sizes[i], float(world.yaws[i]))
                 for i in range(world.n) if world.shapes[i] == "box"]
        spheres = [Sphere(world.positions[i], world.sizes[i][0] / 2)
                   for i in range(world.n) if world.shapes[i] == "sphere"]
        return boxes, spheres

    def _instability(self, world: World) -> str:
        if not np.all(np.isfinite(world.robot)):
            return "robot pose is not finite"
        for i in range(world.n):
            p = world.positions[i]
            if not np.all(np.isfinite(p)):
                return f"object {i} position is not finite"
            if max(abs(p[0]), abs(p[1])) > self.world_half_size or world.bottom(i) < -1e-9:
                return f"object {i} left the world (at {np.round(p, 3).tolist()}, bound {self.world_half_size} m)"
        return ""

    def _record(self, gt: GroundTruth) -> None:
        if self._recorder.enabled:
            self._recorder.set_time("sim_time", seconds=gt.sim_time)
            self._recorder.log_ground_truth(gt, (self._robot.length, self._robot.width, self._robot.height))

    def __repr__(self) -> str:
        return (f"KinematicSimulator(scanner={self.scanner!r}, robot={self.robot!r}, "
                f"roll_distance={self.roll_distance}, lift_margin={self.lift_margin})")
