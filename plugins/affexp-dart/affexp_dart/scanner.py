"""The range scanner: DART ray casting (the reference) or the analytic numpy backend.

Both backends cast the ScannerSpec's rays from the scanner's current pose (the body's
full 3-D pose, so a tilted robot sees a tilted world) against the floor and the
objects, including a load hanging from the magnet, but never against the robot's own
shapes: the real scanner is mounted so that its own body is outside its field of view,
and the magnet or boom would otherwise block the top rows in every scan.

* ``dart``: the physics' ODE detector (like the default FCL one) cannot ray cast, so the
  scanner keeps its own collision group, holding only the floor and object shapes, on a
  ray-capable detector: DART's own (``ray_detector: dart``, exact for boxes and spheres,
  and faster) or Bullet (``ray_detector: bullet``; float32 with rounded box edges, so a
  ray grazing a silhouette can hit or miss where the true box does not). Each ray is
  one ``CollisionGroup.raycast`` call: dartpy offers no batch query.
* ``analytic``: the same geometry, read from the DART world, handed to
  :func:`affexp.simulators.raycast.cast_rays`, which intersects all rays with each
  primitive at once.

Noise is added by the caller, so both backends return exact ranges.
"""

from __future__ import annotations

from typing import Protocol

import dartpy as dart
import numpy as np

from affexp.errors import ConfigError
from affexp.simulators.raycast import Box, Sphere, cast_rays
from affexp.simulators.spec import ScannerSpec
from affexp_dart.world import DartWorld

BACKENDS = ("dart", "analytic")
RAY_DETECTORS = {"dart": dart.collision.DARTCollisionDetector, "bullet": dart.collision.BulletCollisionDetector}


class RangeBackend(Protocol):
    def scan(self, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Exact ranges (``N``) from world-frame ``origin`` along world unit ``directions`` (``N x 3``)."""
        ...


class DartRayScanner:
    """DART ray casts, one ray at a time."""

    def __init__(self, w: DartWorld, spec: ScannerSpec, detector: str = "dart"):
        if detector not in RAY_DETECTORS:
            raise ConfigError(f"unknown scanner.ray_detector {detector!r}; choose one of {', '.join(RAY_DETECTORS)}")
        self._max = spec.max_range
        self._group = RAY_DETECTORS[detector]().createCollisionGroup()
        self._group.addShapeFrame(w.floor)
        for ob in w.objects:
            self._group.addShapeFrame(ob.shape_node)
        # Poses change only between scans: update Bullet once per scan, not once per ray.
        self._group.setAutomaticUpdate(False)
        self._option = dart.collision.RaycastOption()
        self._option.mEnableAllHits = False
        self._option.mSortByClosest = True
        self._result = dart.collision.RaycastResult()

    def scan(self, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
        self._group.update()
        origin = np.asarray(origin, dtype=float)
        ends = origin + self._max * np.asarray(directions, dtype=float)
        out = np.full(len(ends), self._max)
        raycast, option, result = self._group.raycast, self._option, self._result
        for i, end in enumerate(ends):
            result.clear()
            if raycast(origin, end, option, result):
                out[i] = result.mRayHits[0].mFraction * self._max
        return out


class AnalyticScanner:
    """Vectorised ray-primitive intersection of the DART world's current shapes."""

    def __init__(self, w: DartWorld, spec: ScannerSpec):
        self._w = w
        self._max = spec.max_range

    def scan(self, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
        boxes, spheres = [], []
        for ob in self._w.objects:
            t = ob.body.getWorldTransform()
            if ob.spec.shape == "box":
                boxes.append(Box(t.translation(), t.rotation(), np.asarray(ob.spec.size) / 2))
            else:
                spheres.append(Sphere(t.translation(), ob.spec.size[0] / 2))
        return cast_rays(np.asarray(origin, dtype=float), directions, boxes, spheres, self._max, floor_z=0.0)


def make_backend(name: str, w: DartWorld, spec: ScannerSpec, ray_detector: str = "dart") -> RangeBackend:
    if name == "dart":
        return DartRayScanner(w, spec, ray_detector)
    if name == "analytic":
        return AnalyticScanner(w, spec)
    raise ConfigError(f"unknown scanner.backend {name!r}; choose one of {', '.join(BACKENDS)}")


def add_noise(ranges: np.ndarray, sigma: float, max_range: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian range noise on every return; a no-return ray stays exactly ``max_range``.

    A draw is made for every ray, returns or not, so the noise stream advances by the same
    amount for every scan of a given size (what a scene contains never shifts later noise).
    """
    if sigma <= 0:
        return ranges
    noise = rng.normal(0.0, sigma, size=ranges.shape)
    hit = ranges < max_range
    noisy = np.where(hit, ranges + noise, max_range)
    return np.clip(noisy, 1e-6, max_range)
