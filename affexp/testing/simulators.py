"""``check_simulator``: the behaviour every :class:`~affexp.protocols.Simulator` must show.

A plugin runs it in its own tests::

    from affexp.testing import check_simulator
    def test_conformance():
        check_simulator(MySimulator(scanner={"rows": 30, "cols": 30}))

It resets the simulator a handful of times and runs about fifteen actions, so a small
scanner keeps it quick. Failures raise ``AssertionError`` naming the rule that is broken.
The sensor-noise stream counts as part of the dynamic state: ``restore_state`` must
bring it back too, so that observing after a restore repeats the observation made after
the save, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from affexp.errors import ConfigError
from affexp.protocols import Simulator
from affexp.recording import Recorder
from affexp.types import ACTIONS, GroundTruth, Observation, Scene, SceneObject

#: Seed used by the checks (any fixed value would do).
_SEED = 7

#: How far the robot may settle from the origin at reset (metres, radians).
_RESET_TOLERANCE = 0.05


def _require(condition: bool, rule: str, detail: str = "") -> None:
    if not condition:
        raise AssertionError(f"check_simulator: {rule}" + (f" ({detail})" if detail else ""))


def default_scene() -> Scene:
    """A box to the front-left and a sphere to the front-right, both clear of the robot."""
    return Scene(objects=(
        SceneObject("box", (0.25, 0.25, 0.25), (0.9, 0.4), yaw=0.3),
        SceneObject("sphere", (0.2,), (0.8, -0.35)),
    ))


#: A box ahead and to the left, lower than the scanner: it must appear in the left columns
#: of the image, below the horizon, at the place it really is.
_LEFT_BOX = SceneObject("box", (0.3, 0.3, 0.3), (1.2, 0.6))


def check_simulator(sim: Simulator, scene_factory: Callable[[], Scene] | None = None) -> None:
    """Check ``sim`` against the Simulator protocol and the conventions of ``affexp.types``.

    ``scene_factory`` builds the scene used for the determinism and save/restore checks
    (default: :func:`default_scene`); the orientation and encoder checks use scenes of
    their own. The simulator is left reset to an empty scene, not closed.
    """
    _require(isinstance(sim, Simulator), "the object must have every Simulator method",
             f"got {type(sim).__name__}")
    _require(tuple(sim.actions) == ACTIONS, "sim.actions must equal affexp.types.ACTIONS",
             f"got {tuple(sim.actions)!r}")
    scene = scene_factory() if scene_factory is not None else default_scene()
    _require(isinstance(scene, Scene), "scene_factory must return an affexp.types.Scene",
             f"got {type(scene).__name__}")
    _check_reset(sim, scene)
    _check_determinism(sim, scene)
    _check_save_restore(sim, scene)
    _check_unknown_action(sim, scene)
    _check_recorder(sim, scene)
    _check_image_orientation(sim)
    _check_encoders(sim)


# ------------------------------------------------------------------------- pieces
def _check_ground_truth(gt: object, what: str) -> GroundTruth:
    _require(isinstance(gt, GroundTruth), f"{what} must return an affexp.types.GroundTruth",
             f"got {type(gt).__name__}")
    assert isinstance(gt, GroundTruth)
    _require(len(gt.robot_pose) == 3 and all(math.isfinite(v) for v in gt.robot_pose),
             f"{what}: robot_pose must be three finite numbers (x, y, yaw)", f"got {gt.robot_pose}")
    for i, o in enumerate(gt.objects):
        _require(len(o.position) == 3 and all(math.isfinite(v) for v in o.position),
                 f"{what}: object {i} position must be three finite numbers", f"got {o.position}")
        _require(len(o.quaternion) == 4 and abs(math.fsum(q * q for q in o.quaternion) - 1) < 1e-6,
                 f"{what}: object {i} quaternion must be a unit (w, x, y, z)", f"got {o.quaternion}")
    _require(gt.held is None or 0 <= gt.held < len(gt.objects),
             f"{what}: held must be None or an index into objects", f"got {gt.held}")
    return gt


def _check_observation(obs: object, what: str) -> Observation:
    _require(isinstance(obs, Observation), f"{what} must return an affexp.types.Observation",
             f"got {type(obs).__name__}")
    assert isinstance(obs, Observation)
    el, az, r = np.asarray(obs.elevation), np.asarray(obs.azimuth), np.asarray(obs.ranges)
    _require(el.ndim == 1 and az.ndim == 1, f"{what}: elevation and azimuth must be 1-D")
    _require(r.shape == (el.size, az.size), f"{what}: ranges must be len(elevation) x len(azimuth)",
             f"got {r.shape} for {el.size} x {az.size}")
    _require(bool(np.all(np.diff(el) < 0)), f"{what}: elevation must decrease (row 0 is the highest)")
    _require(bool(np.all(np.diff(az) < 0)), f"{what}: azimuth must decrease (column 0 is the leftmost)")
    _require(bool(np.all(np.isfinite(r))), f"{what}: every range must be finite")
    _require(math.isfinite(obs.max_range) and obs.max_range > 0, f"{what}: max_range must be positive")
    _require(bool(np.all((r > 0) & (r <= obs.max_range))), f"{what}: ranges must lie in (0, max_range]",
             f"min {r.min()}, max {r.max()}, max_range {obs.max_range}")
    for name in ("translation", "rotation", "tension"):
        _require(math.isfinite(float(getattr(obs, name))), f"{what}: {name} must be finite")
    _require(len(obs.scanner_origin) == 3, f"{what}: scanner_origin must be (x, y, z)")
    return obs


def _same_observation(a: Observation, b: Observation) -> bool:
    return (np.array_equal(a.ranges, b.ranges) and np.array_equal(a.elevation, b.elevation)
            and np.array_equal(a.azimuth, b.azimuth) and a.max_range == b.max_range
            and a.translation == b.translation and a.rotation == b.rotation and a.tension == b.tension
            and tuple(a.scanner_origin) == tuple(b.scanner_origin))


def _check_reset(sim: Simulator, scene: Scene) -> None:
    gt = _check_ground_truth(sim.reset(scene, seed=_SEED), "reset()")
    _require(gt == sim.ground_truth(), "ground_truth() right after reset() must equal what reset() returned")
    x, y, yaw = gt.robot_pose
    _require(math.hypot(x, y) < _RESET_TOLERANCE and abs(yaw) < _RESET_TOLERANCE,
             "reset() must place the robot at the origin facing +x", f"got pose {gt.robot_pose}")
    _require(len(gt.objects) >= len(scene.objects), "ground truth must list every scene object",
             f"{len(gt.objects)} states for {len(scene.objects)} objects")
    shapes = [o.shape for o in gt.objects[: len(scene.objects)]]
    _require(shapes == [o.shape for o in scene.objects],
             "ground-truth objects must come in the scene's order", f"shapes {shapes}")
    _require((gt.held is not None) == (scene.crane_load is not None),
             "held must be set exactly when the scene has a crane_load", f"held={gt.held}")
    obs = _check_observation(sim.observe(), "observe() after reset()")
    _require(abs(obs.translation) < 1e-3 and abs(obs.rotation) < 1e-3,
             "encoders must read zero right after reset()",
             f"translation {obs.translation}, rotation {obs.rotation}")
    _require(sim.ground_truth() == gt, "observe() must not change the ground truth")


def _episode(sim: Simulator, scene: Scene) -> tuple[list[Observation], list[GroundTruth]]:
    gts = [sim.reset(scene, seed=_SEED)]
    obs = [sim.observe()]
    for action in ("move-forward", "turn-left", "lift"):
        gts.append(sim.act(action))
        obs.append(sim.observe())
    return obs, gts


def _check_determinism(sim: Simulator, scene: Scene) -> None:
    obs_a, gts_a = _episode(sim, scene)
    obs_b, gts_b = _episode(sim, scene)
    for i, (a, b) in enumerate(zip(obs_a, obs_b)):
        _check_observation(a, f"observe() in step {i}")
        _require(_same_observation(a, b), "the same scene and seed must give bit-identical observations",
                 f"step {i} of reset, move-forward, turn-left, lift differs")
    for i, (a, b) in enumerate(zip(gts_a, gts_b)):
        _require(a == b, "the same scene and seed must give identical ground truth", f"step {i} differs")


def _check_save_restore(sim: Simulator, scene: Scene) -> None:
    sim.reset(scene, seed=_SEED)
    sim.act("move-forward")
    state = sim.save_state()
    obs0 = sim.observe()
    gt0 = sim.ground_truth()
    for action in ACTIONS:
        sim.restore_state(state)
        _require(sim.ground_truth() == gt0, "restore_state() must restore the ground truth",
                 f"differs before {action!r}")
        gt = _check_ground_truth(sim.act(action), f"act({action!r})")
        _require(not gt.unstable, f"act({action!r}) must stay stable in the check scene", gt.unstable_reason)
        _require(sim.ground_truth() == gt, f"ground_truth() after act({action!r}) must equal what act() returned")
        sim.restore_state(state)
        _require(sim.ground_truth() == gt0, "save_state/act/restore_state must give the ground truth back",
                 f"after {action!r}")
        _require(_same_observation(sim.observe(), obs0),
                 "save_state/act/restore_state must give the same observation (noise stream included)",
                 f"after {action!r}")


def _check_unknown_action(sim: Simulator, scene: Scene) -> None:
    sim.reset(scene, seed=_SEED)
    try:
        sim.act("no-such-action")
    except ConfigError:
        return
    except Exception as exc:  # noqa: BLE001 - reported as a protocol violation
        raise AssertionError(f"check_simulator: an unknown action must raise affexp.errors.ConfigError, "
                             f"got {type(exc).__name__}: {exc}") from exc
    raise AssertionError("check_simulator: an unknown action must raise affexp.errors.ConfigError, got no error")


def _check_recorder(sim: Simulator, scene: Scene) -> None:
    for recorder in (Recorder.disabled(), None):
        sim.set_recorder(recorder)
        sim.reset(scene, seed=_SEED)
        _check_observation(sim.observe(), f"observe() with set_recorder({recorder!r})")
        _check_ground_truth(sim.act("move-forward"), f"act() with set_recorder({recorder!r})")


def _check_image_orientation(sim: Simulator) -> None:
    empty = sim.reset(Scene(), seed=_SEED)
    before = sim.observe()
    sim.reset(Scene(objects=(_LEFT_BOX,)), seed=_SEED)
    after = sim.observe()
    changed = np.abs(after.ranges - before.ranges) > 0.1
    _require(bool(changed.any()), "a 0.3 m box 1.2 m ahead-left must change the range image")
    rows, cols = np.nonzero(changed)
    _require(float(np.median(after.azimuth[cols])) > 0,
             "an object on the left (+y) must appear at positive azimuth (left columns)")
    _require(float(np.median(after.elevation[rows])) < 0,
             "an object below the scanner must appear at negative elevation (lower rows)")
    pts = after.points()[changed]
    x, y, _ = empty.robot_pose
    lo = np.array([1.05 - x, 0.45 - y, 0.0]) - 0.05
    hi = np.array([1.35 - x, 0.75 - y, 0.3]) + 0.05
    inside = np.all((pts >= lo) & (pts <= hi), axis=1)
    _require(float(inside.mean()) > 0.9, "changed pixels must lie on the box (Observation.points())",
             f"only {inside.mean():.0%} of them within 5 cm of it")


def _check_encoders(sim: Simulator) -> None:
    sim.reset(Scene(), seed=_SEED)
    obs = sim.observe()
    if obs.elevation[-1] < 0:
        mid = int(np.argmin(np.abs(obs.azimuth)))
        p = obs.points()[-1, mid]
        _require(p[0] > 0 and abs(p[2]) < 0.05,
                 "in an empty scene the lowest middle ray must hit the floor ahead (z = 0 in the robot frame)",
                 f"point {p.tolist()}")
    start = sim.ground_truth().robot_pose
    gt = sim.act("move-forward")
    moved = sim.observe()
    _require(moved.translation > obs.translation, "move-forward on an empty scene must increase translation",
             f"{obs.translation} -> {moved.translation}")
    _require(gt.robot_pose[0] - start[0] > 0.01, "move-forward must move the robot along +x from reset",
             f"pose {start} -> {gt.robot_pose}")
    _require(not gt.touched, "move-forward on an empty scene must not touch anything")
    for action, sign in (("turn-left", 1.0), ("turn-right", -1.0)):
        before_yaw, before_rot = sim.ground_truth().robot_pose[2], sim.observe().rotation
        gt = sim.act(action)
        rot = sim.observe().rotation
        _require(sign * (rot - before_rot) > 0, f"{action} must change the rotation encoder with sign {sign:+}",
                 f"{before_rot} -> {rot}")
        dyaw = math.remainder(gt.robot_pose[2] - before_yaw, math.tau)
        _require(sign * dyaw > 0, f"{action} must change the yaw with sign {sign:+} (positive = left)",
                 f"yaw change {dyaw}")
    sim.reset(Scene(), seed=_SEED)
