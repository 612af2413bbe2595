"""Scanner, encoders and rope tension against answers computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from affexp.types import Scene, SceneObject
from affexp_dart.simulator import DartSimulator

pytestmark = pytest.mark.dart

WALL = SceneObject("box", (0.2, 4.0, 1.5), (1.6, 0.0), mass=50.0)   # near face at x = 1.5
WALL_FACE_X = 1.5


def _wall_residuals(obs) -> np.ndarray:
    """Measured minus true range for every ray that meets the wall's face."""
    el, az = np.meshgrid(obs.elevation, obs.azimuth, indexing="ij")
    dx = np.cos(el) * np.cos(az)
    true = (WALL_FACE_X - obs.scanner_origin[0]) / dx
    z = obs.scanner_origin[2] + true * np.sin(el)
    y = true * np.cos(el) * np.sin(az)
    on_face = (dx > 0.2) & (z > 0.05) & (z < 1.45) & (np.abs(y) < 1.9)
    assert on_face.sum() > 100
    return (obs.ranges - true)[on_face]


@pytest.mark.parametrize("backend", ["dart", "analytic"])
def test_exact_scan_of_a_wall_matches_geometry(backend):
    sim = DartSimulator(scanner={"rows": 40, "cols": 40, "noise_sigma": 0.0, "backend": backend})
    sim.reset(Scene(objects=(WALL,)))
    res = _wall_residuals(sim.observe())
    assert np.abs(res).max() < 1e-3


def test_noisy_scan_of_a_wall_has_the_configured_sigma():
    sim = DartSimulator(scanner={"rows": 60, "cols": 60, "noise_sigma": 0.0025, "backend": "analytic"})
    sim.reset(Scene(objects=(WALL,)), seed=3)
    res = _wall_residuals(sim.observe())
    n = res.size
    assert abs(res.mean()) < 4 * 0.0025 / math.sqrt(n)          # unbiased: mean range = true distance
    assert res.std() == pytest.approx(0.0025, rel=0.1)


def test_no_return_reads_max_range_and_noise_follows_the_seed():
    sim = DartSimulator(scanner={"rows": 20, "cols": 20, "backend": "analytic"})
    sim.reset(Scene(), seed=1)
    a = sim.observe()
    assert np.all(a.ranges[0] == a.max_range)                    # +60 deg: nothing above the robot
    sim.reset(Scene(), seed=1)
    assert np.array_equal(sim.observe().ranges, a.ranges)
    sim.reset(Scene(), seed=2)
    assert not np.array_equal(sim.observe().ranges, a.ranges)


def test_encoders_after_forward_and_turns(sim):
    sim.reset(Scene())
    sim.act("move-forward")
    obs = sim.observe()
    assert obs.translation == pytest.approx(0.40, abs=0.005)
    assert abs(obs.rotation) < math.radians(0.5)
    sim.act("turn-left")
    obs = sim.observe()
    assert obs.translation == pytest.approx(0.40, abs=0.005)   # turning in place adds no travel
    assert math.degrees(obs.rotation) == pytest.approx(45.0, abs=2.0)
    gt = sim.act("turn-right")
    obs = sim.observe()
    assert abs(math.degrees(obs.rotation)) < 2.0
    # Differential drive with frictionless casters: odometry is the true heading change.
    assert obs.rotation == pytest.approx(gt.robot_pose[2], abs=math.radians(0.2))


def test_rope_tension_reads_the_load(sim):
    sim.reset(Scene())
    assert abs(sim.observe().tension) < 0.05
    load = SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), mass=3.0)
    sim.reset(Scene(crane_load=load))
    assert sim.observe().tension == pytest.approx(3.0 * 9.81, rel=0.01)


SCENES = [
    Scene(),
    Scene(objects=(SceneObject("box", (0.3, 0.3, 0.3), (0.8, 0.3), yaw=0.4),)),
    Scene(objects=(SceneObject("sphere", (0.3,), (0.7, -0.2)),)),
    Scene(objects=(SceneObject("box", (0.15, 0.15, 0.2), (0.325, 0.0), mass=5.0),),
          crane_load=SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), yaw=0.3, mass=2.0)),
    Scene(objects=(SceneObject("box", (1.0, 0.2, 0.8), (1.5, 0.0), yaw=0.1),)),
]


@pytest.mark.parametrize("scene", SCENES, ids=["empty", "box", "sphere", "loaded", "long-box"])
def test_analytic_backend_agrees_with_dart_ray_casting(scene):
    exact = {"rows": 60, "cols": 60, "noise_sigma": 0.0}
    dart = DartSimulator(scanner={**exact, "backend": "dart"})
    analytic = DartSimulator(scanner={**exact, "backend": "analytic"})
    for action in ("turn-left", "move-forward"):   # a pose that is not the origin
        dart.reset(scene)
        analytic.reset(scene)
        assert dart.act(action) == analytic.act(action)   # the backend never changes the physics
        diff = np.abs(dart.observe().ranges - analytic.observe().ranges)
        assert (diff <= 1e-3).mean() >= 0.999
        assert diff.max() <= 0.02


@pytest.mark.parametrize("backend", ["dart", "analytic"])
def test_scan_after_moving_sees_the_world_where_it_is(backend):
    """Scan points, mapped to the world through the true pose, lie on the floor or the box."""
    sim = DartSimulator(scanner={"rows": 60, "cols": 60, "noise_sigma": 0.0, "backend": backend})
    box = SceneObject("box", (0.3, 0.3, 0.3), (1.0, 1.0), mass=5.0)   # 45 deg to the left
    sim.reset(Scene(objects=(box,)))
    sim.act("move-forward")
    gt = sim.act("turn-left")
    obs = sim.observe()
    x, y, yaw = gt.robot_pose
    hit = obs.ranges < obs.max_range
    p = obs.points()[hit]
    c, s = math.cos(yaw), math.sin(yaw)
    world = np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1], p[:, 2]], axis=1)
    on_floor = np.abs(world[:, 2]) < 1e-3
    off = world[~on_floor]
    assert len(off) > 30
    assert np.all(np.abs(off[:, :2] - 1.0) <= 0.15 + 1e-3) and np.all(off[:, 2] <= 0.3 + 1e-3)
    # the box is roughly ahead now: its pixels are in the middle columns
    cols = np.nonzero(hit & (np.abs(obs.points()[..., 2]) > 1e-3))[1]
    assert abs(float(np.median(obs.azimuth[cols]))) < math.radians(20)
