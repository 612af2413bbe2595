"""``DartSimulator``: the :class:`affexp.protocols.Simulator` built on dartpy.

The constructor only stores its keyword arguments (the Hydra node ``simulator/dart.yaml``
minus ``name``); they are merged over the packaged defaults and validated on first use.
Each ``reset`` builds a fresh DART world for the scene, so the same scene and seed give
bit-identical results whatever ran before.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError, PhysicsError
from affexp.recording import Recorder
from affexp.simulators.spec import RobotSpec, ScannerSpec
from affexp.types import ACTIONS, GroundTruth, Observation, Scene
from affexp_dart import controllers
from affexp_dart.conf import default_config
from affexp_dart.crane import Magnet
from affexp_dart.params import Physics, merge
from affexp_dart.scanner import BACKENDS, RAY_DETECTORS, RangeBackend, add_noise, make_backend
from affexp_dart.truth import ground_truth, instability, robot_transform
from affexp_dart.validation import load_center, validate_scene
from affexp_dart.world import DartWorld, build_floor, build_object, build_robot, make_world, resting_center, yaw_matrix

@dataclass(frozen=True)
class DartState:
    """A snapshot :meth:`DartSimulator.restore_state` brings back exactly.

    ``world`` identifies the DART world it was taken in (by identity): restoring into
    another world, or a copied/unpickled state, first rebuilds ``scene``.
    """

    world: object
    scene: Scene
    skeletons: tuple[tuple[np.ndarray, np.ndarray], ...]
    time: float
    held: int | None
    weld: np.ndarray | None
    encoder_zero: tuple[float, float]
    rng_state: dict[str, Any]
    tension: float
    truth: GroundTruth


@dataclass(frozen=True)
class _Config:
    scanner: ScannerSpec
    backend: str
    ray_detector: str
    robot: RobotSpec
    physics: Physics


class DartSimulator:
    """KURT3D with a crane, one box or sphere (or none), in a DART world."""

    actions: tuple[str, ...] = ACTIONS

    def __init__(self, scanner: dict[str, Any] | None = None, robot: dict[str, Any] | None = None,
                 physics: dict[str, Any] | None = None):
        self.scanner = scanner
        self.robot = robot
        self.physics = physics
        self._cfg: _Config | None = None
        self._w: DartWorld | None = None
        self._recorder = Recorder.disabled()
        self._clock_base = 0.0   # simulated seconds before the current world, for rerun's timeline

    # ----------------------------------------------------------------- config
    def _config(self) -> _Config:
        if self._cfg is None:
            defaults = default_config()
            scanner = {**defaults["scanner"], **dict(self.scanner or {})}
            backend = str(scanner.pop("backend"))
            if backend not in BACKENDS:
                raise ConfigError(f"unknown scanner.backend {backend!r}; choose one of {', '.join(BACKENDS)}")
            ray_detector = str(scanner.pop("ray_detector"))
            if ray_detector not in RAY_DETECTORS:
                raise ConfigError(f"unknown scanner.ray_detector {ray_detector!r}; "
                                  f"choose one of {', '.join(RAY_DETECTORS)}")
            robot = {**defaults["robot"], **dict(self.robot or {})}
            physics = Physics.from_config(merge(defaults["physics"], dict(self.physics or {}), "physics"))
            self._cfg = _Config(ScannerSpec.from_config(scanner), backend, ray_detector,
                                RobotSpec.from_config(robot), physics)
        return self._cfg

    @property
    def scanner_spec(self) -> ScannerSpec:
        return self._config().scanner

    @property
    def robot_spec(self) -> RobotSpec:
        return self._config().robot

    @property
    def physics_params(self) -> Physics:
        return self._config().physics

    # ------------------------------------------------------------------ build
    def _build(self, scene: Scene) -> None:
        cfg = self._config()
        world = make_world(cfg.physics)
        floor = build_floor(world, cfg.physics, cfg.physics.world_half_extent + cfg.scanner.max_range)
        w = DartWorld(world, floor, build_robot(world, cfg.robot, cfg.physics))
        for i, obj in enumerate(scene.objects):
            w.objects.append(build_object(world, obj, i, cfg.physics, resting_center(obj), yaw_matrix(obj.yaw)))
        self._magnet = Magnet(w, cfg.physics)
        if scene.crane_load is not None:
            load = scene.crane_load
            w.objects.append(build_object(world, load, len(w.objects), cfg.physics,
                                          load_center(load, cfg.robot), yaw_matrix(load.yaw)))
            self._magnet.attach(len(w.objects) - 1)
        self._w = w
        self._world_token = object()
        self._scene = scene
        self._stepper = controllers.Stepper(w, cfg.physics)
        self._odometry = controllers.Odometry(w, cfg.physics)
        self._backend: RangeBackend = make_backend(cfg.backend, w, cfg.scanner, cfg.ray_detector)
        self._directions = cfg.scanner.directions().reshape(-1, 3)
        self._attach_recorder()

    def _require_world(self) -> DartWorld:
        if self._w is None:
            raise ConfigError("the DART simulator has no scene yet; call reset(scene) first")
        return self._w

    # --------------------------------------------------------------- protocol
    def reset(self, scene: Scene, seed: int = 0) -> GroundTruth:
        if not isinstance(scene, Scene):
            raise ConfigError(f"reset() needs an affexp.types.Scene, got {type(scene).__name__}; "
                              f"use Scene.from_dict or Scene.load")
        cfg = self._config()
        validate_scene(scene, cfg.robot, cfg.physics.world_half_extent, cfg.physics.crane.magnet_size)
        if self._w is not None:
            self._clock_base += self._w.world.getTime()
        self._build(scene)
        w = self._require_world()
        reason = ""
        try:
            self._stepper.hold(cfg.physics.reset_settle_time)
            self._stepper.check()
        except controllers.Unstable as exc:
            reason = str(exc)
        self._clock_base += w.world.getTime()
        w.world.setTime(0.0)
        self._rng = np.random.default_rng(seed)
        self._encoder_zero = self._odometry.wheels()
        self._tension = self._magnet.tension()
        self._truth = ground_truth(w, self._magnet.held, False, reason)
        self._log_truth()
        return self._truth

    def observe(self) -> Observation:
        w = self._require_world()
        cfg = self._config()
        t = robot_transform(w)
        if not np.all(np.isfinite(t)):
            raise PhysicsError("cannot scan: the physics blew up in the last action; reset() or restore_state() first")
        rot = t[:3, :3]
        origin = rot @ np.asarray(cfg.scanner.origin) + t[:3, 3]
        ranges = self._backend.scan(origin, self._directions @ rot.T).reshape(cfg.scanner.rows, cfg.scanner.cols)
        ranges = add_noise(ranges, cfg.scanner.noise_sigma, cfg.scanner.max_range, self._rng)
        translation, rotation = self._odometry.read(self._encoder_zero)
        obs = Observation(
            ranges=ranges,
            elevation=cfg.scanner.elevation,
            azimuth=cfg.scanner.azimuth,
            max_range=cfg.scanner.max_range,
            translation=float(translation),
            rotation=float(rotation),
            tension=float(self._tension),
            scanner_origin=cfg.scanner.origin,
        )
        if self._recorder.enabled:
            self._recorder.set_time("sim_time", seconds=self._clock())
            self._recorder.log_observation(obs)
        return obs

    def act(self, action: str) -> GroundTruth:
        if action not in ACTIONS:
            raise ConfigError(f"unknown action {action!r}; the DART simulator's actions are {', '.join(ACTIONS)}")
        w = self._require_world()
        if self._truth.unstable:
            reason = self._truth.unstable_reason
            if not reason.startswith("still unstable"):
                reason = f"still unstable ({reason}); reset or restore first"
            self._truth = ground_truth(w, self._magnet.held, False, reason)
            return self._truth
        cfg = self._config()
        self._stepper.touched = False
        steps_before = self._stepper.steps
        reason = ""
        try:
            controllers.run(action, self._stepper, cfg.robot, self._magnet)
        except controllers.Unstable as exc:
            reason = str(exc)
        reason = reason or instability(w, cfg.physics)
        if not reason and self._stepper.steps != steps_before:   # the rope force describes the last step
            self._tension = self._magnet.tension()
        self._truth = ground_truth(w, self._magnet.held, self._stepper.touched, reason)
        self._log_truth()
        return self._truth

    def ground_truth(self) -> GroundTruth:
        self._require_world()
        return self._truth

    def save_state(self) -> DartState:
        w = self._require_world()
        return DartState(
            world=self._world_token,
            scene=self._scene,
            skeletons=tuple((s.getPositions().copy(), s.getVelocities().copy()) for s in w.skeletons),
            time=w.world.getTime(),
            held=self._magnet.held,
            weld=None if self._magnet.rel is None else self._magnet.rel.copy(),
            encoder_zero=self._encoder_zero,
            rng_state=copy.deepcopy(self._rng.bit_generator.state),
            tension=self._tension,
            truth=self._truth,
        )

    def restore_state(self, state: DartState) -> None:
        if not isinstance(state, DartState):
            raise ConfigError(f"restore_state() needs a state from DartSimulator.save_state(), got {type(state).__name__}")
        clock = self._clock()
        if self._w is None or state.world is not self._world_token:
            self._build(state.scene)
            self._world_token = state.world
        w = self._require_world()
        for skel, (q, v) in zip(w.skeletons, state.skeletons, strict=True):
            skel.setPositions(q)
            skel.setVelocities(v)
        w.world.setTime(state.time)
        self._clock_base = clock - state.time   # rerun's timeline never runs backwards
        self._magnet.restore(state.held, state.weld)
        self._stepper.rope_target = 0.0
        self._encoder_zero = state.encoder_zero
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = copy.deepcopy(state.rng_state)
        self._tension = state.tension
        self._truth = state.truth

    def set_recorder(self, recorder: Recorder | None) -> None:
        self._recorder = recorder if recorder is not None else Recorder.disabled()
        if self._w is not None:
            self._attach_recorder()

    def close(self) -> None:
        self._w = None
        self._backend = None  # type: ignore[assignment]

    # -------------------------------------------------------------- recording
    def _clock(self) -> float:
        return self._clock_base + (self._w.world.getTime() if self._w is not None else 0.0)

    def _attach_recorder(self) -> None:
        """Log poses at 20 Hz of simulated time during actions, but only while recording."""
        if self._recorder.enabled:
            self._stepper.on_tick = self._log_poses
            self._stepper.tick_every = max(1, round(0.05 / self._config().physics.time_step))
        else:
            self._stepper.on_tick = None

    def _log_poses(self) -> None:
        self._recorder.set_time("sim_time", seconds=self._clock())
        w = self._require_world()
        self._recorder.log_ground_truth(ground_truth(w, self._magnet.held, self._stepper.touched, ""),
                                        self._robot_size())
        self._log_magnet()

    def _log_truth(self) -> None:
        if self._recorder.enabled:
            self._recorder.set_time("sim_time", seconds=self._clock())
            self._recorder.log_ground_truth(self._truth, self._robot_size())
            self._log_magnet()

    def _log_magnet(self) -> None:
        """The magnet plate and its rope, so that a recording shows the crane at work."""
        rr = self._recorder.rr()
        robot = self._require_world().robot
        centre = robot.magnet.getWorldTransform().translation()
        # The rope hangs from where the magnet sits when fully raised (the joint's origin).
        hook = robot.chassis.getWorldTransform().matrix() @ robot.rope.getTransformFromParentBodyNode().matrix()
        size = self._config().physics.crane.magnet_size
        self._recorder.log("world/magnet", rr.Boxes3D(centers=[centre], sizes=[size], colors=[(90, 90, 90)]))
        self._recorder.log("world/rope", rr.LineStrips3D([[hook[:3, 3], centre]], colors=[(40, 40, 40)]))

    def _robot_size(self) -> tuple[float, float, float]:
        r = self._config().robot
        return (r.length, r.width, r.height)
