"""Each action's physical outcome, measured from ground truth on the real DART world."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import affexp
from affexp.collection.sampler import build_sampler
from affexp.types import Scene, SceneObject

pytestmark = pytest.mark.dart

G = 9.81
MAGNET_X = 0.225 + 0.10   # RobotSpec: body half length + magnet_ahead


def _moved(a, b) -> float:
    return math.dist(a.position[:2], b.position[:2])


def test_forward_on_free_ground_goes_40cm_keeping_heading(sim):
    sim.reset(Scene())
    gt = sim.act("move-forward")
    x, y, yaw = gt.robot_pose
    assert x == pytest.approx(0.40, abs=0.02)
    assert abs(y) < 0.005
    assert abs(math.degrees(yaw)) < 2.0
    assert not gt.touched and not gt.unstable


@pytest.mark.parametrize("action, sign", [("turn-left", 1), ("turn-right", -1)])
def test_turns_45_degrees_in_place(sim, action, sign):
    sim.reset(Scene())
    gt = sim.act(action)
    assert math.degrees(gt.robot_pose[2]) == pytest.approx(sign * 45.0, abs=2.0)
    assert math.hypot(*gt.robot_pose[:2]) < 0.01


def test_heavy_box_blocks_the_robot(sim):
    box = SceneObject("box", (0.3, 0.3, 0.3), (0.55, 0.0), mass=8.0)
    start = sim.reset(Scene(objects=(box,)))
    gt = sim.act("move-forward")
    # The front face (x + 0.225) stops at the box's near face (0.40), give or take a shove.
    assert gt.robot_pose[0] < 0.40 - 0.225 + 0.03
    assert _moved(gt.objects[0], start.objects[0]) < 0.03
    assert gt.touched


def test_box_hit_off_centre_deflects_or_blocks(sim):
    box = SceneObject("box", (0.3, 0.3, 0.3), (0.55, 0.22), mass=8.0)
    sim.reset(Scene(objects=(box,)))
    gt = sim.act("move-forward")
    x, _, yaw = gt.robot_pose
    assert gt.touched
    assert x < 0.38 or abs(math.degrees(yaw)) > 5.0   # not a free 40 cm straight run


def test_sphere_is_pushed_and_rolls_away(sim):
    ball = SceneObject("sphere", (0.3,), (0.5, 0.0), mass=1.0)
    start = sim.reset(Scene(objects=(ball,)))
    gt = sim.act("move-forward")
    assert gt.touched
    assert gt.objects[0].position[0] - start.objects[0].position[0] > 0.2
    assert gt.robot_pose[0] == pytest.approx(0.40, abs=0.02)


def test_lift_attaches_a_centred_box_and_carries_it(sim):
    box = SceneObject("box", (0.15, 0.15, 0.2), (MAGNET_X, 0.0), mass=5.0)
    sim.reset(Scene(objects=(box,)))
    gt = sim.act("lift")
    assert gt.held == 0
    assert gt.objects[0].position[2] > 0.45          # hangs from the raised magnet (0.60 - 0.10)
    assert sim.observe().tension == pytest.approx(5.0 * G, rel=0.02)
    carried = sim.act("move-forward")
    assert carried.held == 0
    assert carried.objects[0].position[0] == pytest.approx(MAGNET_X + carried.robot_pose[0], abs=0.02)


@pytest.mark.parametrize("scene", [
    Scene(objects=(SceneObject("box", (0.15, 0.15, 0.2), (MAGNET_X + 0.07, 0.0), mass=5.0),)),   # off-centre
    Scene(objects=(SceneObject("sphere", (0.15,), (MAGNET_X + 0.01, 0.0), mass=1.0),)),           # no flat top
    Scene(),                                                                                       # nothing
], ids=["box-off-centre", "sphere", "nothing"])
def test_lift_does_not_attach_anything_else(sim, scene):
    start = sim.reset(scene)
    gt = sim.act("lift")
    assert gt.held is None
    assert not gt.unstable
    for before, after in zip(start.objects, gt.objects):
        assert after.position[2] == pytest.approx(before.position[2], abs=0.01)
    assert abs(sim.observe().tension) < 0.1


def test_lift_while_loaded_does_nothing(sim):
    load = SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), mass=2.0)
    start = sim.reset(Scene(crane_load=load))
    before = sim.observe()
    gt = sim.act("lift")
    assert gt.held == start.held == 0
    assert gt.objects == start.objects and gt.robot_pose == start.robot_pose
    assert sim.observe().tension == before.tension


def test_drop_on_a_centred_box_stays_stacked(sim):
    base = SceneObject("box", (0.15, 0.15, 0.2), (MAGNET_X, 0.0), mass=5.0)
    load = SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), mass=2.0)
    sim.reset(Scene(objects=(base,), crane_load=load))
    gt = sim.act("drop")
    assert gt.held is None
    top = gt.objects[1]
    assert top.position[2] == pytest.approx(0.2 + 0.05, abs=0.01)
    assert _moved(top, gt.objects[0]) < 0.02
    assert abs(sim.observe().tension) < 0.1


def test_drop_on_the_floor_lands_in_front_of_the_robot(sim):
    load = SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), mass=2.0)
    sim.reset(Scene(crane_load=load))
    gt = sim.act("drop")
    assert gt.held is None
    x, y, z = gt.objects[0].position
    assert z == pytest.approx(0.05, abs=0.005)
    assert x == pytest.approx(MAGNET_X, abs=0.02) and abs(y) < 0.02


def test_drop_on_a_sphere_falls_off(sim):
    ball = SceneObject("sphere", (0.15,), (MAGNET_X, 0.03), mass=1.0)
    load = SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), mass=2.0)
    sim.reset(Scene(objects=(ball,), crane_load=load))
    gt = sim.act("drop")
    assert gt.held is None
    assert gt.objects[1].position[2] < 0.1   # on the floor (or leaning), not on the 15 cm ball


def test_drop_while_empty_leaves_the_scene_as_it_was(sim):
    box = SceneObject("box", (0.2, 0.2, 0.2), (0.8, 0.3), mass=5.0)
    start = sim.reset(Scene(objects=(box,)))
    gt = sim.act("drop")
    assert gt.held is None
    assert _moved(gt.objects[0], start.objects[0]) < 1e-6


@pytest.mark.parametrize("index", [0, 1, 2])
def test_a_box_the_coverage_sampler_places_for_a_turn_is_lifted_after_that_turn(sim, index):
    """``collect.sampler.turn_clearance``: the box stands clear of the body (the scene builds)
    and of the corners' sweep (the turn does not touch it), and the turn brings it under
    the magnet."""
    node = yaml.safe_load((Path(affexp.__file__).parent / "conf" / "collect" / "sampler" / "coverage.yaml").read_text())
    node.update(placement={"area": 0.0, "magnet": 0.0, "one_action": 1.0}, n_objects={"none": 0, "one": 1, "two": 0},
                p_box=1.0, p_crane_loaded=0.0, turn_clearance=True)
    sampler, rng = build_sampler(node), np.random.default_rng(100 + index)
    scene = next(s for s in (sampler.sample(rng) for _ in range(50))
                 if abs(math.atan2(s.objects[0].position[1], s.objects[0].position[0])) > math.radians(20))
    box = scene.objects[0]
    sim.reset(scene)
    turned = sim.act("turn-left" if box.position[1] > 0 else "turn-right")
    assert not turned.touched and _moved(turned.objects[0], box) < 0.005
    assert sim.act("lift").held == 0
