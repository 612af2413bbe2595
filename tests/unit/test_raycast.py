"""Analytic ray casting: distances that can be worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from affexp.errors import ConfigError
from affexp.simulators.raycast import Box, Sphere, cast_rays


def unit(*v: float) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def rays(*dirs: np.ndarray) -> np.ndarray:
    return np.stack(dirs)


ORIGIN = np.array([0.0, 0.0, 0.5])


def test_floor_distance_follows_elevation() -> None:
    el = np.deg2rad([-10.0, -30.0, -90.0])
    d = np.stack([np.cos(el), np.zeros(3), np.sin(el)], axis=1)
    r = cast_rays(ORIGIN, d, max_range=100.0)
    np.testing.assert_allclose(r, 0.5 / np.sin(-el))


def test_nothing_hit_reads_exactly_max_range() -> None:
    d = rays(unit(1, 0, 0), unit(0, 0, 1), unit(1, 1, 0.1))
    r = cast_rays(ORIGIN, d, max_range=8.0)
    assert r.tolist() == [8.0, 8.0, 8.0]


def test_hit_beyond_max_range_is_clipped() -> None:
    r = cast_rays(ORIGIN, rays(unit(1, 0, -0.01)), max_range=8.0)
    assert r[0] == 8.0


def test_floor_can_be_left_out() -> None:
    r = cast_rays(ORIGIN, rays(unit(0, 0, -1)), max_range=8.0, floor_z=None)
    assert r[0] == 8.0


def test_wall_of_a_large_box() -> None:
    wall = Box.from_yaw(center=(2.05, 0.0, 1.0), size=(0.1, 10.0, 2.0))
    d = rays(unit(1, 0, 0), unit(1, 1, 0), unit(1, -0.5, 0.2))
    r = cast_rays(ORIGIN, d, boxes=[wall], max_range=8.0, floor_z=None)
    # distance to the plane x = 2 along a direction with x component c is 2 / c
    np.testing.assert_allclose(r, [2.0, 2.0 * math.sqrt(2), 2.0 / unit(1, -0.5, 0.2)[0]])


def test_nearest_face_of_a_rotated_box() -> None:
    # A cube rotated by 45 deg presents an edge at distance (centre - half diagonal).
    cube = Box.from_yaw(center=(3.0, 0.0, 0.5), size=(1.0, 1.0, 1.0), yaw=math.pi / 4)
    r = cast_rays(ORIGIN, rays(unit(1, 0, 0)), boxes=[cube], floor_z=None)
    np.testing.assert_allclose(r, [3.0 - math.sqrt(0.5)])


def test_box_with_pitch_rotation_uses_its_own_frame() -> None:
    # Rotate a thin slab 90 deg about y: its thin axis (x) now points along z.
    rot_y = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    slab = Box(center=np.array([0.0, 0.0, 2.0]), rotation=rot_y, half_extents=np.array([0.1, 1.0, 1.0]))
    r = cast_rays(ORIGIN, rays(unit(0, 0, 1)), boxes=[slab], floor_z=None)
    np.testing.assert_allclose(r, [2.0 - 0.1 - 0.5])


def test_sphere_front_surface() -> None:
    ball = Sphere(center=np.array([2.0, 0.0, 0.5]), radius=0.25)
    r = cast_rays(ORIGIN, rays(unit(1, 0, 0)), spheres=[ball], floor_z=None)
    np.testing.assert_allclose(r, [1.75])


def test_sphere_off_axis_chord() -> None:
    ball = Sphere(center=np.array([2.0, 0.0, 0.5]), radius=0.5)
    d = unit(2.0, 0.3, 0.0)
    # closest approach p = |c x d|, entry at (c . d) - sqrt(r^2 - p^2)
    c = np.array([2.0, 0.0, 0.0])
    along = c @ d
    perp2 = c @ c - along**2
    r = cast_rays(ORIGIN, rays(d), spheres=[ball], floor_z=None)
    np.testing.assert_allclose(r, [along - math.sqrt(0.25 - perp2)])


def test_tangent_ray_touches_sphere_and_passing_ray_misses() -> None:
    ball = Sphere(center=np.array([2.0, 0.5, 0.5]), radius=0.5)
    d = rays(unit(1, 0, 0), unit(1, -0.01, 0))
    r = cast_rays(ORIGIN, d, spheres=[ball], floor_z=None)
    np.testing.assert_allclose(r[0], 2.0)  # tangent at (2, 0, 0.5)
    assert r[1] == 8.0


def test_grazing_box_edge_is_a_hit_and_just_outside_is_not() -> None:
    box = Box.from_yaw(center=(2.0, 0.5, 0.5), size=(1.0, 1.0, 1.0))  # face y = 0 contains the ray
    r = cast_rays(ORIGIN, rays(unit(1, 0, 0)), boxes=[box], floor_z=None)
    np.testing.assert_allclose(r, [1.5])
    shifted = Box.from_yaw(center=(2.0, 0.5 + 1e-9, 0.5), size=(1.0, 1.0, 1.0))
    r = cast_rays(ORIGIN, rays(unit(1, 0, 0)), boxes=[shifted], floor_z=None)
    assert r[0] == 8.0


def test_ray_parallel_to_box_outside_its_slab_misses() -> None:
    box = Box.from_yaw(center=(2.0, 0.0, 2.0), size=(1.0, 1.0, 1.0))
    r = cast_rays(ORIGIN, rays(unit(1, 0, 0)), boxes=[box], floor_z=None)
    assert r[0] == 8.0


def test_origin_inside_box_or_sphere_reads_the_exit_surface() -> None:
    box = Box.from_yaw(center=(0.0, 0.0, 0.5), size=(2.0, 2.0, 2.0))
    ball = Sphere(center=np.array([0.0, 0.0, 0.5]), radius=0.3)
    r_box = cast_rays(ORIGIN, rays(unit(1, 0, 0), unit(0, 1, 0)), boxes=[box], floor_z=None)
    r_ball = cast_rays(ORIGIN, rays(unit(1, 1, 1)), spheres=[ball], floor_z=None)
    np.testing.assert_allclose(r_box, [1.0, 1.0])
    np.testing.assert_allclose(r_ball, [0.3])


def test_box_behind_the_origin_is_not_seen() -> None:
    box = Box.from_yaw(center=(-2.0, 0.0, 0.5), size=(1.0, 1.0, 1.0))
    r = cast_rays(ORIGIN, rays(unit(1, 0, 0)), boxes=[box], floor_z=None)
    assert r[0] == 8.0


def test_nearest_of_several_primitives_wins() -> None:
    near = Box.from_yaw(center=(1.5, 0.0, 0.5), size=(0.2, 0.2, 0.2))
    far = Sphere(center=np.array([3.0, 0.0, 0.5]), radius=0.5)
    d = rays(unit(1, 0, 0), unit(1, 0, -0.1))
    r = cast_rays(ORIGIN, d, boxes=[near], spheres=[far])
    np.testing.assert_allclose(r[0], 1.4)
    # The second ray passes under the small box (z = 0.36 < 0.4 at x = 1.4) and enters the
    # sphere before reaching the floor: solve |o + t d - c| = 0.5 for the smaller root.
    d1 = unit(1, 0, -0.1)
    oc = ORIGIN - far.center
    b = d1 @ oc
    np.testing.assert_allclose(r[1], -b - math.sqrt(b * b - (oc @ oc - 0.25)))


def test_image_shaped_directions_keep_their_shape() -> None:
    d = np.broadcast_to(unit(0, 0, -1), (4, 5, 3))
    r = cast_rays(ORIGIN, d)
    assert r.shape == (4, 5)
    np.testing.assert_allclose(r, 0.5)


def test_agrees_with_a_per_ray_reference_on_random_scenes() -> None:
    rng = np.random.default_rng(3)
    boxes = [Box.from_yaw(rng.uniform([1, -2, 0.1], [4, 2, 1.0]), rng.uniform(0.1, 0.8, 3), rng.uniform(-3, 3))
             for _ in range(3)]
    spheres = [Sphere(rng.uniform([1, -2, 0.1], [4, 2, 1.0]), float(rng.uniform(0.05, 0.4))) for _ in range(3)]
    # aim most rays near the primitives (hits, misses and grazes), the rest anywhere
    centres = np.array([p.center for p in [*boxes, *spheres]])
    targets = centres[rng.integers(0, len(centres), 150)] + rng.normal(scale=0.4, size=(150, 3))
    d = np.concatenate([targets - ORIGIN, rng.normal(size=(50, 3))])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    fast = cast_rays(ORIGIN, d, boxes, spheres, max_range=8.0)
    # reference: march each ray finely and report the first sample inside any primitive
    ts = np.linspace(1e-4, 8.0, 8001)
    pts = ORIGIN + ts[None, :, None] * d[:, None, :]
    inside = pts[..., 2] <= 0.0
    for b in boxes:
        local = (pts - b.center) @ b.rotation
        inside |= np.all(np.abs(local) <= b.half_extents, axis=-1)
    for s in spheres:
        inside |= np.linalg.norm(pts - s.center, axis=-1) <= s.radius
    first = np.where(inside.any(axis=1), ts[np.argmax(inside, axis=1)], 8.0)
    step = ts[1] - ts[0]
    assert (fast < cast_rays(ORIGIN, d, max_range=8.0)).sum() > 30  # the objects were really hit
    assert np.all(fast <= first + 1e-9)
    assert np.all(first - fast <= step + 1e-9)


def test_rejects_bad_inputs() -> None:
    with pytest.raises(ConfigError, match="unit vectors"):
        cast_rays(ORIGIN, rays(np.array([2.0, 0.0, 0.0])))
    with pytest.raises(ConfigError, match="origin"):
        cast_rays(np.zeros(2), rays(unit(1, 0, 0)))
    with pytest.raises(ConfigError, match="half_extents"):
        Box.from_yaw((0, 0, 0), (1.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match="orthonormal"):
        Box(np.zeros(3), 2 * np.eye(3), np.ones(3))
    with pytest.raises(ConfigError, match="radius"):
        Sphere(np.zeros(3), -1.0)
