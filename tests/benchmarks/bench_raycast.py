"""Rays per second of the analytic caster, against a per-ray Python loop.

Run: ``.venv/bin/python tests/benchmarks/bench_raycast.py``. The scene is a typical
interaction scene (floor, two boxes, one sphere, one held box) seen by the default scanner.
The naive way intersects one ray at a time with the same maths in plain Python; it is timed
on a subset of the rays and reported per ray. Last, a whole kinematic-simulator interaction
(observe, act, observe: what one relation instance costs) at the default 180 x 180 scan.
"""

from __future__ import annotations

import math
import time

import numpy as np

from affexp.simulators.kinematic import KinematicSimulator
from affexp.simulators.raycast import Box, Sphere, cast_rays
from affexp.simulators.spec import ScannerSpec
from affexp.types import Scene, SceneObject

ORIGIN = np.array([0.20, 0.0, 0.40])
BOXES = [
    Box.from_yaw((1.0, 0.3, 0.15), (0.3, 0.3, 0.3), 0.4),
    Box.from_yaw((0.6, -0.5, 0.1), (0.2, 0.4, 0.2), -0.2),
    Box.from_yaw((0.325, 0.0, 0.5), (0.2, 0.2, 0.2), 0.0),
]
SPHERES = [Sphere(np.array([1.2, -0.2, 0.15]), 0.15)]


def naive_ray(o: np.ndarray, d: np.ndarray, max_range: float) -> float:
    best = math.inf
    if d[2] != 0:
        t = -o[2] / d[2]
        if t > 0:
            best = t
    for b in BOXES:
        lo_o = b.rotation.T @ (o - b.center)
        ld = b.rotation.T @ d
        tn, tf = -math.inf, math.inf
        for k in range(3):
            h = b.half_extents[k]
            if ld[k] == 0:
                if abs(lo_o[k]) > h:
                    tn, tf = math.inf, -math.inf
                continue
            t1, t2 = (-h - lo_o[k]) / ld[k], (h - lo_o[k]) / ld[k]
            tn, tf = max(tn, min(t1, t2)), min(tf, max(t1, t2))
        if tn <= tf:
            t = tn if tn > 0 else tf
            if t > 0:
                best = min(best, t)
    for s in SPHERES:
        oc = o - s.center
        bq = float(d @ oc)
        disc = bq * bq - (float(oc @ oc) - s.radius**2)
        if disc >= 0:
            r = math.sqrt(disc)
            t = -bq - r if -bq - r > 0 else -bq + r
            if t > 0:
                best = min(best, t)
    return min(best, max_range)


def rays_per_second(dirs: np.ndarray, repeats: int) -> float:
    cast_rays(ORIGIN, dirs, BOXES, SPHERES)  # warm-up
    start = time.perf_counter()
    for _ in range(repeats):
        cast_rays(ORIGIN, dirs, BOXES, SPHERES)
    return repeats * dirs.shape[0] * dirs.shape[1] / (time.perf_counter() - start)


def main() -> None:
    for n in (90, 180):
        dirs = ScannerSpec(rows=n, cols=n).directions()
        fast = rays_per_second(dirs, repeats=20)
        flat = dirs.reshape(-1, 3)
        subset = flat[:: max(1, flat.shape[0] // 2000)]
        start = time.perf_counter()
        naive = [naive_ray(ORIGIN, d, 8.0) for d in subset]
        naive_rate = len(subset) / (time.perf_counter() - start)
        np.testing.assert_allclose(naive, cast_rays(ORIGIN, subset, BOXES, SPHERES), rtol=1e-9)
        print(f"{n}x{n}: vectorised {fast / 1e6:6.2f} M rays/s ({n * n / fast * 1e3:6.2f} ms/scan); "
              f"per-ray loop {naive_rate / 1e3:6.1f} k rays/s; speed-up x{fast / naive_rate:,.0f}")

    sim = KinematicSimulator()
    scene = Scene(objects=(SceneObject("box", (0.3, 0.3, 0.3), (1.0, 0.3), yaw=0.4),
                           SceneObject("sphere", (0.3,), (1.2, -0.2))))
    sim.reset(scene, seed=0)
    state = sim.save_state()
    start = time.perf_counter()
    n = 0
    for _ in range(10):
        for action in sim.actions:
            sim.restore_state(state)
            sim.observe()
            sim.act(action)
            sim.observe()
            n += 1
    per = (time.perf_counter() - start) / n
    print(f"kinematic simulator, 180x180: {per * 1e3:6.2f} ms per relation instance "
          f"(observe, act, observe); 5 000 instances in {5000 * per:5.1f} s")


if __name__ == "__main__":
    main()
