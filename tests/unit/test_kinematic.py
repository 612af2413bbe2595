"""The kinematic simulator: every rule as an outcome read from ground truth and sensors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from affexp import registry
from affexp.errors import ConfigError
from affexp.recording import Recorder
from affexp.simulators.kinematic import KinematicSimulator
from affexp.simulators.spec import RobotSpec, ScannerSpec
from affexp.testing import check_simulator
from affexp.types import ACTIONS, Scene, SceneObject

ROBOT = RobotSpec()
FRONT = ROBOT.length / 2            # 0.225
MAGNET_X = ROBOT.magnet_x           # 0.325
CONF = Path(__file__).resolve().parents[2] / "conf" / "simulator" / "kinematic.yaml"

#: 15 rows every 10 deg (row 6 is level), 37 columns every 5 deg (column 18 is ahead).
EXACT_SCANNER = {"rows": 15, "cols": 37, "noise_sigma": 0.0}


def box(x: float, y: float, size: float | tuple[float, float, float] = 0.2, **kw) -> SceneObject:
    s = (size, size, size) if isinstance(size, float) else size
    return SceneObject("box", s, (x, y), **kw)


def ball(x: float, y: float, d: float = 0.2, **kw) -> SceneObject:
    return SceneObject("sphere", (d,), (x, y), **kw)


def run(scene: Scene, *actions: str, **params):
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10}, **params)
    gt = sim.reset(scene, seed=1)
    for a in actions:
        gt = sim.act(a)
    return sim, gt


# ------------------------------------------------------------------ conformance
def test_check_simulator_passes_with_default_and_small_scanners() -> None:
    check_simulator(KinematicSimulator())
    check_simulator(KinematicSimulator(scanner={"rows": 20, "cols": 24, "noise_sigma": 0.0}))


def test_registered_as_kinematic_and_config_matches_the_specs() -> None:
    cfg = yaml.safe_load(CONF.read_text())
    sim = registry.build("simulator", cfg)
    assert isinstance(sim, KinematicSimulator)
    assert ScannerSpec.from_config(cfg["scanner"]) == ScannerSpec()
    assert RobotSpec.from_config(cfg["robot"]) == RobotSpec()
    default = KinematicSimulator()
    for key, value in cfg.items():
        if key not in ("name", "scanner", "robot"):
            assert getattr(default, key) == value, key


def test_constructor_stores_parameters_unchanged() -> None:
    scanner = {"rows": 12, "cols": 12}
    sim = KinematicSimulator(scanner=scanner, roll_distance=0.5)
    assert sim.scanner is scanner and sim.roll_distance == 0.5 and sim.robot is None


# ---------------------------------------------------------------- move-forward
def test_move_forward_on_empty_floor() -> None:
    sim, gt = run(Scene(), "move-forward")
    np.testing.assert_allclose(gt.robot_pose, (0.4, 0.0, 0.0))
    assert not gt.touched
    assert sim.observe().translation == pytest.approx(0.4)


def test_box_in_path_stops_the_robot_at_contact() -> None:
    scene = Scene(objects=(box(FRONT + 0.2 + 0.1, 0.05),))
    sim, gt = run(scene, "move-forward")
    np.testing.assert_allclose(gt.robot_pose, (0.2, 0.0, 0.0), atol=1e-12)
    assert gt.touched
    assert gt.objects[0].position == pytest.approx((0.525, 0.05, 0.1))
    assert sim.observe().translation == pytest.approx(0.2)


def test_rotated_box_stops_the_robot_at_its_corner() -> None:
    scene = Scene(objects=(box(0.6, 0.0, yaw=math.pi / 4),))
    _, gt = run(scene, "move-forward")
    assert gt.robot_pose[0] == pytest.approx(0.6 - 0.1 * math.sqrt(2) - FRONT)


def test_moves_along_the_heading_after_a_turn() -> None:
    c = math.sqrt(0.5)
    # a box aligned with the turned robot, 0.7 m along the diagonal: face at 0.6, gap 0.375
    scene = Scene(objects=(box(0.7 * c, 0.7 * c, yaw=math.pi / 4),))
    _, gt = run(scene, "turn-left", "move-forward")
    np.testing.assert_allclose(gt.robot_pose, (0.375 * c, 0.375 * c, math.pi / 4), atol=1e-12)
    assert gt.touched


def test_far_or_lateral_box_does_not_block() -> None:
    scene = Scene(objects=(box(FRONT + 0.4 + 0.15, 0.0), box(0.5, 0.3)))
    _, gt = run(scene, "move-forward")
    assert gt.robot_pose[0] == pytest.approx(0.4)
    assert not gt.touched


def test_sphere_in_path_rolls_ahead_of_the_robot() -> None:
    _, gt = run(Scene(objects=(ball(0.5, 0.05),)), "move-forward")
    assert gt.robot_pose[0] == pytest.approx(0.4)
    assert gt.touched
    assert gt.objects[0].position == pytest.approx((FRONT + 0.4 + 0.1 + 0.3, 0.05, 0.1))


def test_roll_distance_is_configurable() -> None:
    _, gt = run(Scene(objects=(ball(0.5, 0.0),)), "move-forward", roll_distance=0.0)
    assert gt.objects[0].position[0] == pytest.approx(FRONT + 0.4 + 0.1)


def test_sphere_jammed_against_a_box_blocks_the_robot() -> None:
    # sphere surface 0.4..0.6, box face at 0.7: the sphere rolls 0.1 and the robot stops behind it
    _, gt = run(Scene(objects=(ball(0.5, 0.0), box(0.8, 0.0))), "move-forward")
    assert gt.objects[0].position[0] == pytest.approx(0.6)
    assert gt.robot_pose[0] == pytest.approx(0.6 - 0.1 - FRONT)
    assert gt.touched


def test_sphere_clipped_by_a_front_corner_is_nudged_sideways() -> None:
    _, gt = run(Scene(objects=(ball(0.5, 0.2),)), "move-forward")
    assert gt.robot_pose[0] == pytest.approx(0.4)
    assert gt.touched
    assert gt.objects[0].position == pytest.approx((0.5, ROBOT.width / 2 + 0.1, 0.1))


def test_box_above_the_body_does_not_block() -> None:
    _, gt = run(Scene(objects=(box(0.5, 0.0, z=0.6),)), "move-forward")
    assert gt.robot_pose[0] == pytest.approx(0.4)


def test_sphere_rolled_out_of_the_world_is_unstable() -> None:
    _, gt = run(Scene(objects=(ball(0.5, 0.0),)), "move-forward", world_half_size=1.0)
    assert gt.unstable and "left the world" in gt.unstable_reason


# ------------------------------------------------------------------------ turns
@pytest.mark.parametrize("action,sign", [("turn-left", 1), ("turn-right", -1)])
def test_turn_in_place(action: str, sign: int) -> None:
    sim, gt = run(Scene(), action)
    np.testing.assert_allclose(gt.robot_pose, (0.0, 0.0, sign * math.pi / 4), atol=1e-12)
    assert sim.observe().rotation == pytest.approx(sign * math.pi / 4)
    assert sim.observe().translation == 0.0


@pytest.mark.parametrize("action,sign", [("turn-left", 1), ("turn-right", -1)])
def test_box_beside_the_body_stops_the_turn(action: str, sign: int) -> None:
    # Box face at y = 0.2, x in [-0.15, 0.15]: its corner (+-0.15, 0.2), 0.25 m from the
    # centre, enters the turning body at acos(0.165 / 0.25) - atan2(0.15, 0.2) = 11.8 deg;
    # in 3 deg steps the turn stops at 9 deg.
    contact = math.degrees(math.acos(0.165 / 0.25) - math.atan2(0.15, 0.2))
    assert 9 < contact < 12
    sim, gt = run(Scene(objects=(box(0.0, 0.3, (0.3, 0.2, 0.2)),)), action)
    assert gt.robot_pose[2] == pytest.approx(sign * math.radians(9.0))
    assert gt.touched
    assert sim.observe().rotation == pytest.approx(sign * math.radians(9.0))


def test_turn_pushes_a_close_sphere_out_of_the_turning_circle() -> None:
    radius = math.hypot(ROBOT.length, ROBOT.width) / 2
    _, gt = run(Scene(objects=(ball(0.34, 0.0),)), "turn-left")
    assert gt.robot_pose[2] == pytest.approx(math.pi / 4)
    assert gt.touched
    assert gt.objects[0].position == pytest.approx((radius + 0.1, 0.0, 0.1))


# ------------------------------------------------------------------------- lift
def test_lift_raises_a_centred_box_and_carries_it() -> None:
    sim, gt = run(Scene(objects=(box(MAGNET_X, 0.0, mass=2.0),)), "lift")
    assert gt.held == 0
    assert gt.objects[0].position == pytest.approx((MAGNET_X, 0.0, ROBOT.magnet_raised_z - 0.1))
    assert sim.observe().tension == pytest.approx(2.0 * 9.81)
    gt = sim.act("move-forward")
    assert gt.objects[0].position == pytest.approx((MAGNET_X + 0.4, 0.0, 0.5))
    gt = sim.act("turn-left")
    c = math.sqrt(0.5)
    assert gt.objects[0].position == pytest.approx((0.4 + MAGNET_X * c, MAGNET_X * c, 0.5))
    assert gt.objects[0].yaw == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("scene", [
    Scene(objects=(box(MAGNET_X, 0.095),)),          # axis 5 mm from the edge: off-centre
    Scene(objects=(ball(MAGNET_X, 0.0),)),           # no flat top
    Scene(),                                         # nothing under the magnet
    Scene(objects=(box(MAGNET_X, 0.0, (0.2, 0.2, 0.7)),)),  # top above the raised magnet
], ids=["off-centre", "sphere", "nothing", "too-tall"])
def test_lift_without_a_liftable_box_changes_nothing(scene: Scene) -> None:
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    before = sim.reset(scene)
    gt = sim.act("lift")
    assert gt.held is None
    assert gt.objects == before.objects
    assert sim.observe().tension == 0.0


def test_lift_margin_decides_off_centre() -> None:
    scene = Scene(objects=(box(MAGNET_X, 0.095),))
    _, gt = run(scene, "lift", lift_margin=0.0)
    assert gt.held == 0


def test_lift_takes_the_top_box_of_a_stack() -> None:
    scene = Scene(objects=(box(MAGNET_X, 0.0), box(MAGNET_X, 0.0, 0.1, z=0.25)))
    _, gt = run(scene, "lift")
    assert gt.held == 1
    assert gt.objects[0].position == pytest.approx((MAGNET_X, 0.0, 0.1))


def test_lift_while_loaded_changes_nothing() -> None:
    scene = Scene(objects=(box(MAGNET_X, 0.0, 0.1),), crane_load=box(0.0, 0.0, 0.15))
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    before = sim.reset(scene)
    assert before.held == 1
    gt = sim.act("lift")
    assert gt.held == 1 and gt.objects == before.objects


# ------------------------------------------------------------------------- drop
def test_crane_load_hangs_under_the_raised_magnet() -> None:
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    gt = sim.reset(Scene(crane_load=box(5.0, 5.0, 0.2, mass=3.0)))
    assert gt.held == 0
    assert gt.objects[0].position == pytest.approx((MAGNET_X, 0.0, 0.5))
    assert sim.observe().tension == pytest.approx(3.0 * 9.81)


def test_drop_onto_the_floor() -> None:
    sim, gt = run(Scene(crane_load=box(0.0, 0.0, 0.2)), "drop")
    assert gt.held is None
    assert gt.objects[0].position == pytest.approx((MAGNET_X, 0.0, 0.1))
    assert sim.observe().tension == 0.0


def test_drop_stacks_on_a_box_under_the_magnet() -> None:
    _, gt = run(Scene(objects=(box(MAGNET_X, 0.0),), crane_load=box(0.0, 0.0, 0.15)), "drop")
    assert gt.objects[1].position == pytest.approx((MAGNET_X, 0.0, 0.2 + 0.075))


def test_drop_onto_a_sphere_falls_beside_it() -> None:
    _, gt = run(Scene(objects=(ball(MAGNET_X, 0.0),), crane_load=box(0.0, 0.0, 0.1)), "drop")
    assert gt.objects[1].position == pytest.approx((MAGNET_X, 0.1 + math.hypot(0.05, 0.05), 0.05))
    assert gt.objects[0].position == pytest.approx((MAGNET_X, 0.0, 0.1))


def test_drop_without_a_load_changes_nothing() -> None:
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    before = sim.reset(Scene(objects=(box(MAGNET_X, 0.0),)))
    assert sim.act("drop").objects == before.objects


def test_lift_then_drop_puts_the_box_back() -> None:
    _, gt = run(Scene(objects=(box(MAGNET_X, 0.02, 0.15, yaw=0.3),)), "lift", "drop")
    assert gt.held is None
    assert gt.objects[0].position == pytest.approx((MAGNET_X, 0.02, 0.075))
    assert gt.objects[0].yaw == pytest.approx(0.3)


# ------------------------------------------------------------------ observation
def test_box_ahead_appears_at_its_range() -> None:
    sim = KinematicSimulator(scanner=EXACT_SCANNER)
    sim.reset(Scene(objects=(box(1.1, 0.0, (0.2, 0.4, 0.6)),)))
    obs = sim.observe()
    assert obs.elevation[6] == pytest.approx(0.0) and obs.azimuth[18] == pytest.approx(0.0)
    assert obs.ranges[6, 18] == pytest.approx(1.0 - 0.2)
    # after a left turn the box is 45 deg to the right, seen from the swung scanner
    sim.act("turn-left")
    obs = sim.observe()
    assert obs.azimuth[27] == pytest.approx(-math.pi / 4)
    assert obs.ranges[6, 27] == pytest.approx(1.0 - 0.2 * math.sqrt(0.5))
    assert obs.ranges[6, 18] == obs.max_range


def test_empty_scene_floor_below_and_no_return_above() -> None:
    sim = KinematicSimulator(scanner=EXACT_SCANNER)
    sim.reset(Scene())
    obs = sim.observe()
    assert np.all(obs.ranges[:7] == obs.max_range)
    np.testing.assert_allclose(obs.ranges[-1], 0.4 / math.sin(math.radians(80)))


def test_held_load_is_seen_in_the_upper_rows() -> None:
    sim = KinematicSimulator(scanner={"rows": 36, "cols": 36, "noise_sigma": 0.0})
    sim.reset(Scene(objects=(box(MAGNET_X, 0.0),)))
    upper = sim.observe().elevation > 0
    assert np.all(sim.observe().ranges[upper] == 8.0)
    sim.act("lift")
    assert np.any(sim.observe().ranges[upper] < 8.0)


def test_noise_follows_the_seed_and_sigma() -> None:
    sim = KinematicSimulator(scanner={"rows": 60, "cols": 60, "noise_sigma": 0.01})
    exact = KinematicSimulator(scanner={"rows": 60, "cols": 60, "noise_sigma": 0.0})
    exact.reset(Scene())
    truth = exact.observe().ranges
    sim.reset(Scene(), seed=3)
    a, b = sim.observe().ranges, sim.observe().ranges
    sim.reset(Scene(), seed=3)
    assert np.array_equal(sim.observe().ranges, a)
    assert not np.array_equal(a, b)
    hit = truth < 8.0
    assert np.all(a[~hit] == 8.0)
    assert np.std(a[hit] - truth[hit]) == pytest.approx(0.01, rel=0.1)


# ------------------------------------------------------------ state & validation
def test_save_and_restore_round_trip() -> None:
    sim = KinematicSimulator(scanner={"rows": 20, "cols": 20})
    sim.reset(Scene(objects=(box(MAGNET_X, 0.0), ball(0.6, -0.3))), seed=5)
    state = sim.save_state()
    obs0, gt0 = sim.observe(), sim.ground_truth()
    for action in ACTIONS:
        sim.act(action)
    sim.restore_state(state)
    assert sim.ground_truth() == gt0
    assert np.array_equal(sim.observe().ranges, obs0.ranges)


def test_restoring_a_state_from_another_scene_is_refused() -> None:
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    sim.reset(Scene(objects=(box(1.0, 0.0),)))
    state = sim.save_state()
    sim.reset(Scene())
    with pytest.raises(ConfigError, match="another scene"):
        sim.restore_state(state)


@pytest.mark.parametrize("scene,match", [
    (Scene(objects=(box(0.2, 0.0),)), "overlaps the robot body"),
    (Scene(objects=(ball(0.0, 0.2),)), "overlaps the robot body"),
    (Scene(objects=(box(2.95, 0.0),)), "outside the world"),
    (Scene(crane_load=ball(0.0, 0.0)), "crane_load must be a box"),
    (Scene(objects=(box(1.0, 0.0, z=0.05),)), "below the floor"),
], ids=["box-in-body", "sphere-in-body", "outside", "sphere-load", "below-floor"])
def test_invalid_scenes_are_config_errors(scene: Scene, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        KinematicSimulator(scanner={"rows": 10, "cols": 10}).reset(scene)


def test_touching_the_body_is_allowed() -> None:
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    gt = sim.reset(Scene(objects=(box(FRONT + 0.1, 0.0),)))
    assert not gt.unstable
    assert sim.act("move-forward").robot_pose[0] == 0.0


def test_bad_parameters_and_use_before_reset_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="scanner key"):
        KinematicSimulator(scanner={"rowz": 3})
    with pytest.raises(ConfigError, match="roll_distance"):
        KinematicSimulator(roll_distance=-1.0)
    with pytest.raises(ConfigError, match="reset"):
        KinematicSimulator().observe()


def test_recorder_writes_a_recording(tmp_path: Path) -> None:
    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    rec = Recorder.to_file(tmp_path / "k.rrd")
    sim.set_recorder(rec)
    sim.reset(Scene(objects=(ball(0.6, 0.0),)))
    sim.observe()
    sim.act("move-forward")
    rec.flush()
    sim.close()
    assert (tmp_path / "k.rrd").stat().st_size > 0


# --------------------------------------------- check_simulator catches violations
class _WrongActions(KinematicSimulator):
    actions = ("move-forward", "lift")


class _ForgetsNoise(KinematicSimulator):
    def restore_state(self, state) -> None:
        rng_state = self._rng.bit_generator.state
        super().restore_state(state)
        self._rng.bit_generator.state = rng_state


class _WrongError(KinematicSimulator):
    def act(self, action: str):
        if action not in self.actions:
            raise ValueError(action)
        return super().act(action)


class _Mirrored(KinematicSimulator):
    def observe(self):
        obs = super().observe()
        return type(obs)(**{**obs.__dict__, "ranges": obs.ranges[:, ::-1]})


class _Unseeded(KinematicSimulator):
    def reset(self, scene, seed=0):
        self._calls = getattr(self, "_calls", 0) + 1
        return super().reset(scene, seed + self._calls)


@pytest.mark.parametrize("cls,match", [
    (_WrongActions, "ACTIONS"),
    (_ForgetsNoise, "noise stream"),
    (_WrongError, "ConfigError"),
    (_Mirrored, "positive azimuth"),
    (_Unseeded, "bit-identical"),
])
def test_check_simulator_catches_a_broken_simulator(cls: type, match: str) -> None:
    with pytest.raises(AssertionError, match=match):
        check_simulator(cls(scanner={"rows": 20, "cols": 24}))
