"""Reading what really happened: poses, the stability verdict, the ground-truth value."""

from __future__ import annotations

import math

import numpy as np

from affexp.types import GroundTruth, ObjectState
from affexp_dart.params import Physics
from affexp_dart.world import DartWorld


def quaternion_wxyz(rot: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` of a rotation matrix, with ``w >= 0``."""
    m = np.asarray(rot, dtype=float)
    if not np.all(np.isfinite(m)):   # a blown-up state: report it, do not fail on it
        return (math.nan, math.nan, math.nan, math.nan)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = ((m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s)
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = ((m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = ((m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s)
    if q[0] < 0:
        q = tuple(-v for v in q)
    n = math.sqrt(sum(v * v for v in q))
    return tuple(float(v / n) for v in q)  # type: ignore[return-value]


def robot_transform(w: DartWorld) -> np.ndarray:
    """World-from-robot 4x4: the body frame moved down to the floor (types.py's robot frame)."""
    t = w.robot.chassis.getWorldTransform().matrix().copy()
    t[:3, 3] -= t[:3, 2] * w.robot.chassis_z
    return t


def robot_pose(w: DartWorld) -> tuple[float, float, float]:
    t = robot_transform(w)
    return (float(t[0, 3]), float(t[1, 3]), float(math.atan2(t[1, 0], t[0, 0])))


def instability(w: DartWorld, physics: Physics) -> str:
    """Why the state is not a physical outcome, or '' if it is."""
    lim = physics.stability
    for skel in w.skeletons:
        q, v = skel.getPositions(), skel.getVelocities()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return f"NaN or inf in the state of {skel.getName()}"
    bodies = [w.robot.chassis] + [ob.body for ob in w.objects]
    for body in bodies:
        lin = np.linalg.norm(body.getLinearVelocity())
        ang = np.linalg.norm(body.getAngularVelocity())
        if lin > lim.max_linear_speed:
            return f"{body.getName()} moves at {lin:.3g} m/s (> {lim.max_linear_speed})"
        if ang > lim.max_angular_speed:
            return f"{body.getName()} spins at {ang:.3g} rad/s (> {lim.max_angular_speed})"
    for wheel in w.robot.wheels:
        speed = abs(wheel.getVelocity(0))
        if speed > lim.max_angular_speed:
            return f"{wheel.getName()} spins at {speed:.3g} rad/s (> {lim.max_angular_speed})"
    up = w.robot.chassis.getWorldTransform().rotation()[2, 2]
    if up < math.cos(math.radians(lim.max_tilt_deg)):
        return f"the robot tipped over ({math.degrees(math.acos(max(-1.0, min(1.0, up)))):.0f} deg from upright)"
    half = physics.world_half_extent
    for ob in w.objects:
        p = ob.body.getWorldTransform().translation()
        if abs(p[0]) > half or abs(p[1]) > half or p[2] < -0.5 or p[2] > 2 * half:
            return f"{ob.body.getName()} left the world at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f})"
    return ""


def ground_truth(w: DartWorld, held: int | None, touched: bool, unstable_reason: str) -> GroundTruth:
    objects = []
    for ob in w.objects:
        t = ob.body.getWorldTransform()
        p = t.translation()
        objects.append(ObjectState(ob.spec.shape, ob.spec.size, (float(p[0]), float(p[1]), float(p[2])),
                                   quaternion_wxyz(t.rotation())))
    return GroundTruth(
        robot_pose=robot_pose(w),
        objects=tuple(objects),
        held=held,
        touched=bool(touched),
        unstable=bool(unstable_reason),
        unstable_reason=unstable_reason,
        sim_time=float(w.world.getTime()),
    )
