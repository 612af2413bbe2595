"""Analytic ray casting against oriented boxes, spheres and a floor plane.

This is the range scanner of the kinematic simulator and of the DART plugin's analytic
backend, so that both worlds produce the same range image for the same geometry. Every
primitive is intersected with all rays at once (numpy, no Python loop over rays):

* oriented boxes by the slab method in the box's own frame,
* spheres by the ray-sphere quadratic,
* the floor as the plane ``z = floor_z``.

A ray's range is the smallest ``t > 0`` at which it meets any surface. Primitives are
closed sets, so a ray that just grazes an edge or is tangent to a sphere counts as a hit.
A ray that starts inside a primitive meets that primitive where it leaves it (its surface
seen from the inside); a simulator that keeps its scanner outside objects never sees this.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from affexp.errors import ConfigError

#: Directions whose squared norm is further than this from 1 are rejected.
_UNIT_TOLERANCE = 1e-6
#: Stands in for a zero direction component in the slab test (see ``_hit_box``).
_PARALLEL = 1e-300


def _frozen_array(value: object, shape: tuple[int, ...], what: str) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise ConfigError(f"{what} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{what} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Box:
    """An oriented box: ``rotation`` maps box-frame vectors to the world frame."""

    center: np.ndarray
    rotation: np.ndarray
    half_extents: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _frozen_array(self.center, (3,), "Box.center"))
        rot = _frozen_array(self.rotation, (3, 3), "Box.rotation")
        if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6):
            raise ConfigError("Box.rotation must be orthonormal (a rotation matrix world-from-box)")
        object.__setattr__(self, "rotation", rot)
        half = _frozen_array(self.half_extents, (3,), "Box.half_extents")
        if np.any(half <= 0):
            raise ConfigError(f"Box.half_extents must be positive, got {half.tolist()}")
        object.__setattr__(self, "half_extents", half)

    @classmethod
    def from_yaw(cls, center: Sequence[float], size: Sequence[float], yaw: float = 0.0) -> "Box":
        """A box of full ``size`` (length_x, width_y, height_z) rotated by ``yaw`` about +z."""
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return cls(np.asarray(center, dtype=float), rot, np.asarray(size, dtype=float) / 2)


@dataclass(frozen=True, eq=False)
class Sphere:
    center: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _frozen_array(self.center, (3,), "Sphere.center"))
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ConfigError(f"Sphere.radius must be positive, got {self.radius}")
        object.__setattr__(self, "radius", float(self.radius))


def _first_positive(t_near: np.ndarray, t_far: np.ndarray, hit: np.ndarray) -> np.ndarray:
    """Per ray, the entry distance if it is ahead, else the exit distance, else inf."""
    t = np.where(t_near > 0, t_near, t_far)
    return np.where(hit & (t > 0), t, np.inf)


def _slab(o: np.ndarray, d: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Slab test in the box frame: origin ``o`` (3,), directions ``d`` (M, 3)."""
    # A ray parallel to a slab is in it for every t when its origin lies between the two
    # planes (closed) and for no t otherwise. A tiny stand-in for the zero component gives
    # exactly that (huge |t| of opposite signs inside, of equal signs outside, 0 on a plane)
    # without branching.
    inv = 1.0 / np.where(d == 0.0, _PARALLEL, d)
    t1 = (-h - o) * inv
    t2 = (h - o) * inv
    lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
    # column by column: a length-3 reduction along axis 1 is several times slower in numpy
    t_near = np.maximum(np.maximum(lo[:, 0], lo[:, 1]), lo[:, 2])
    t_far = np.minimum(np.minimum(hi[:, 0], hi[:, 1]), hi[:, 2])
    return _first_positive(t_near, t_far, t_near <= t_far)


def _hit_box(origin: np.ndarray, dirs: np.ndarray, box: Box) -> np.ndarray:
    # Only rays that meet the box's bounding sphere can meet the box: the cheap sphere test
    # culls most of a scan, and the slab test runs on the few rays left.
    bound = float(np.linalg.norm(box.half_extents)) * (1 + 1e-9)  # corners included despite rounding
    reach = _hit_sphere_interval(origin, dirs, box.center, bound)
    out = np.full(dirs.shape[0], np.inf)
    idx = np.flatnonzero(reach)
    if idx.size:
        o = box.rotation.T @ (origin - box.center)       # origin in the box frame
        d = dirs[idx] @ box.rotation                      # = (R^T d) for every row
        out[idx] = _slab(o, d, box.half_extents)
    return out


def _hit_sphere_interval(origin: np.ndarray, dirs: np.ndarray, center: np.ndarray, radius: float) -> np.ndarray:
    """Rays whose line meets the sphere somewhere ahead of the origin (closed)."""
    oc = origin - center
    b = dirs @ oc
    disc = b * b - (oc @ oc - radius**2)
    return (disc >= 0) & ((b <= 0) | (oc @ oc <= radius**2))


def _hit_sphere(origin: np.ndarray, dirs: np.ndarray, sphere: Sphere) -> np.ndarray:
    oc = origin - sphere.center
    b = dirs @ oc
    disc = b * b - (oc @ oc - sphere.radius**2)
    hit = disc >= 0
    root = np.sqrt(np.where(hit, disc, 0.0))
    return _first_positive(-b - root, -b + root, hit)


def _hit_floor(origin: np.ndarray, dirs: np.ndarray, floor_z: float) -> np.ndarray:
    dz = dirs[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (floor_z - origin[2]) / dz
    return np.where((dz != 0) & (t > 0), t, np.inf)


def cast_rays(
    origin: np.ndarray,
    directions: np.ndarray,
    boxes: Sequence[Box] = (),
    spheres: Sequence[Sphere] = (),
    max_range: float = 8.0,
    floor_z: float | None = 0.0,
) -> np.ndarray:
    """Distance from ``origin`` to the first surface along each unit direction.

    ``directions`` is ``N x 3`` (or ``H x W x 3``; the result then has shape ``H x W``).
    A ray that meets nothing within ``max_range`` reads exactly ``max_range``.
    ``floor_z=None`` leaves the floor out.
    """
    origin = np.asarray(origin, dtype=float)
    if origin.shape != (3,):
        raise ConfigError(f"ray origin must have shape (3,), got {origin.shape}")
    dirs = np.asarray(directions, dtype=float)
    if dirs.shape[-1:] != (3,):
        raise ConfigError(f"ray directions must have shape (..., 3), got {dirs.shape}")
    out_shape = dirs.shape[:-1]
    dirs = dirs.reshape(-1, 3)
    if not max_range > 0:
        raise ConfigError(f"max_range must be positive, got {max_range}")
    if dirs.size and np.abs(np.einsum("ij,ij->i", dirs, dirs) - 1.0).max() > _UNIT_TOLERANCE:
        raise ConfigError("ray directions must be unit vectors; normalise them before casting")

    best = np.full(dirs.shape[0], np.inf)
    if floor_z is not None:
        np.minimum(best, _hit_floor(origin, dirs, float(floor_z)), out=best)
    for box in boxes:
        np.minimum(best, _hit_box(origin, dirs, box), out=best)
    for sphere in spheres:
        np.minimum(best, _hit_sphere(origin, dirs, sphere), out=best)
    np.minimum(best, float(max_range), out=best)
    return best.reshape(out_shape)
