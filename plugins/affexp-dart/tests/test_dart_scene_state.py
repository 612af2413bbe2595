"""Scenes as values, clear errors, exact reset/save/restore, instability, recording."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from affexp import registry
from affexp.errors import ConfigError
from affexp.recording import Recorder
from affexp.types import ACTIONS, Scene, SceneObject
from affexp_dart.conf import default_config
from affexp_dart.simulator import DartSimulator

pytestmark = pytest.mark.dart

BOX = SceneObject("box", (0.15, 0.15, 0.2), (0.325, 0.0), mass=5.0)
LOAD = SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), mass=2.0)
BALL = SceneObject("sphere", (0.2,), (0.7, -0.3), mass=1.0)


@pytest.mark.parametrize("scene, words", [
    (Scene(objects=(SceneObject("box", (0.3, 0.3, 0.3), (0.2, 0.0)),)), "overlaps the robot"),
    (Scene(objects=(SceneObject("sphere", (0.4,), (0.0, 0.3)),)), "overlaps the robot"),
    (Scene(objects=(SceneObject("box", (0.3, 0.3, 0.3), (9.0, 0.0)),)), "outside the world"),
    (Scene(objects=(BALL, SceneObject("box", (0.2, 0.2, 0.2), (0.75, -0.3)))), "overlap"),
    (Scene(objects=(SceneObject("box", (0.2, 0.2, 0.2), (0.8, 0.0), z=0.05),)), "below the floor"),
    (Scene(crane_load=SceneObject("sphere", (0.1,), (0.0, 0.0))), "must be a box"),
    (Scene(crane_load=SceneObject("box", (0.4, 0.1, 0.2), (0.0, 0.0))), "overlap the robot"),
    (Scene(objects=(SceneObject("box", (0.2, 0.2, 0.6), (0.325, 0.0)),), crane_load=LOAD), "overlap"),
    (Scene(objects=(SceneObject("box", (0.15, 0.15, 0.7), (0.34, 0.0)),)), "raised magnet"),
])
def test_unbuildable_scenes_raise_one_line_config_errors(sim, scene, words):
    with pytest.raises(ConfigError, match=words) as info:
        sim.reset(scene)
    assert "\n" not in str(info.value)


def test_bad_objects_are_refused_when_described():
    with pytest.raises(ConfigError, match="positive"):
        SceneObject("box", (0.2, -0.1, 0.2), (1.0, 0.0))
    with pytest.raises(ConfigError, match="unknown object shape"):
        SceneObject("cone", (0.2,), (1.0, 0.0))


def test_stacked_scene_touching_is_allowed(sim):
    top = SceneObject("box", (0.1, 0.1, 0.1), (0.8, 0.0), z=0.25)
    gt = sim.reset(Scene(objects=(SceneObject("box", (0.2, 0.2, 0.2), (0.8, 0.0), mass=5.0), top)))
    assert gt.objects[1].position[2] == pytest.approx(0.25, abs=1e-3)


def test_unknown_action_lists_the_actions(sim):
    sim.reset(Scene())
    with pytest.raises(ConfigError, match="move-forward, turn-left"):
        sim.act("jump")


def test_unknown_config_keys_are_errors():
    with pytest.raises(ConfigError, match="wheel_torqe"):
        DartSimulator(physics={"drive": {"wheel_torqe": 1.0}}).reset(Scene())
    with pytest.raises(ConfigError, match="backend"):
        DartSimulator(scanner={"backend": "raytracer"}).reset(Scene())


def test_scene_from_yaml_builds_the_same_world(sim):
    scene = Scene(objects=(BOX, BALL))
    again = Scene.from_dict(yaml.safe_load(yaml.safe_dump(scene.to_dict())))
    a = sim.reset(scene, seed=4)
    obs_a = sim.observe()
    b = sim.reset(again, seed=4)
    assert a == b
    assert np.array_equal(sim.observe().ranges, obs_a.ranges)


def test_two_simulators_agree_bit_for_bit():
    cfg = {"scanner": {"rows": 24, "cols": 24, "backend": "dart"}}   # noise on
    runs = []
    for _ in range(2):
        sim = DartSimulator(**cfg)
        sim.reset(Scene(objects=(BALL,)), seed=9)
        out = [sim.observe().ranges]
        for action in ("move-forward", "turn-right", "move-forward"):
            out.append(sim.act(action))
            out.append(sim.observe().ranges)
        runs.append(out)
    for a, b in zip(*runs):
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b


@pytest.mark.parametrize("scene", [Scene(objects=(BOX,)), Scene(objects=(BALL,), crane_load=LOAD)],
                         ids=["box-under-magnet", "loaded"])
def test_every_action_from_a_restored_state_repeats_exactly(sim, scene):
    sim.reset(scene, seed=5)
    state = sim.save_state()
    first = {}
    for action in ACTIONS:
        sim.restore_state(state)
        first[action] = (sim.act(action), sim.observe())
    for action in reversed(ACTIONS):
        sim.restore_state(state)
        gt, obs = sim.act(action), sim.observe()
        assert gt == first[action][0], action
        assert np.array_equal(obs.ranges, first[action][1].ranges) and obs.tension == first[action][1].tension


def test_restore_into_another_scene_or_from_a_copy_rebuilds_it(sim):
    sim.reset(Scene(crane_load=LOAD))
    state = sim.save_state()
    loaded = sim.act("move-forward")
    sim.reset(Scene(objects=(BALL,)))
    sim.restore_state(state)
    assert sim.ground_truth() == state.truth
    assert sim.act("move-forward") == loaded
    other = DartSimulator(scanner={"rows": 30, "cols": 30, "noise_sigma": 0.0, "backend": "analytic"})
    other.restore_state(copy.deepcopy(state))   # a fresh simulator, a copied state
    assert other.act("move-forward") == loaded


@pytest.mark.parametrize("physics, scene", [
    ({"time_step": 0.2}, Scene(objects=(SceneObject("sphere", (0.3,), (0.5, 0.0)),))),   # a real blow-up
    ({"stability": {"max_linear_speed": 0.05}}, Scene()),                                # a strict threshold
], ids=["huge-time-step", "speed-threshold"])
def test_blow_up_is_reported_not_raised(physics, scene):
    sim = DartSimulator(scanner={"rows": 10, "cols": 10, "backend": "analytic"}, physics=physics)
    assert not sim.reset(scene).unstable
    gt = sim.act("move-forward")
    assert gt.unstable and "moves at" in gt.unstable_reason
    again = sim.act("turn-left")
    assert again.unstable and again.unstable_reason.startswith("still unstable (")
    assert again.unstable_reason.count("still unstable") == 1
    sim.reset(scene)
    assert not sim.ground_truth().unstable


class _Stream:
    """Stands in for a rerun RecordingStream and remembers what was logged where."""

    def __init__(self):
        self.logged: list[tuple[str, str]] = []
        self.times: list[float] = []

    def log(self, path, archetype, static=False):
        self.logged.append((path, type(archetype).__name__))

    def set_time(self, timeline, duration=None, sequence=None):
        assert timeline == "sim_time"
        self.times.append(duration)


def test_recording_logs_scans_and_poses_on_sim_time(sim):
    stream = _Stream()
    sim.set_recorder(Recorder(stream))
    sim.reset(Scene(objects=(BALL,)))
    sim.observe()
    sim.act("move-forward")
    sim.observe()
    kinds = set(stream.logged)
    assert {("world/robot/scan", "Points3D"), ("scan/range", "DepthImage"), ("world/robot", "Transform3D"),
            ("world/robot/body", "Boxes3D"), ("world/objects/0", "Ellipsoids3D"), ("world/magnet", "Boxes3D"),
            ("world/rope", "LineStrips3D")} <= kinds
    robot_logs = sum(1 for p, _ in stream.logged if p == "world/robot")
    assert robot_logs > 20                       # poses during the action, not only at its ends
    assert stream.times == sorted(stream.times)  # the timeline never runs backwards


def test_recording_to_an_rrd_file(sim, tmp_path):
    recorder = Recorder.to_file(tmp_path / "dart.rrd")
    sim.set_recorder(recorder)
    sim.reset(Scene(objects=(BOX,)))
    sim.observe()
    sim.act("lift")
    sim.observe()
    recorder.flush()
    assert (tmp_path / "dart.rrd").stat().st_size > 1000


def test_registry_builds_it_from_the_packaged_yaml():
    node = {"name": "dart", **default_config()}
    node["scanner"] = {**node["scanner"], "rows": 8, "cols": 8}
    sim = registry.build("simulator", node)
    assert isinstance(sim, DartSimulator)
    assert sim.reset(Scene()).robot_pose == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
