"""Floor-plane geometry for the kinematic simulator's rules.

Everything here is 2-D (the floor plane): footprints of boxes are oriented rectangles,
footprints of spheres are circles, and the robot body is the axis-aligned rectangle
``[-L/2, L/2] x [-W/2, W/2]`` in its own frame.
"""

from __future__ import annotations

import math

import numpy as np

#: Overlaps shallower than this (metres) count as touching, not penetrating.
TOUCH = 1e-9


def rot2(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def to_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World ``(M, 2)`` points into the frame of ``pose = (x, y, yaw)``."""
    return (np.asarray(points, dtype=float) - pose[:2]) @ rot2(float(pose[2]))


def from_frame(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """``(M, 2)`` points given in the frame of ``pose`` into the world."""
    return np.asarray(points, dtype=float) @ rot2(float(pose[2])).T + pose[:2]


def rect_corners(center: np.ndarray, half: np.ndarray, yaw: float) -> np.ndarray:
    """Corners ``(4, 2)`` of an oriented rectangle, counter-clockwise."""
    local = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float) * half
    return local @ rot2(yaw).T + center


def band_section(poly: np.ndarray, half_width: float) -> tuple[float, float] | None:
    """The x-extent of a convex polygon inside the band ``|y| <= half_width``.

    This is what a body of that width driving along +x would meet: the polygon's leftmost
    and rightmost points over the band. None when the polygon misses the band.
    """
    xs: list[float] = [float(p[0]) for p in poly if abs(p[1]) <= half_width]
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        for line in (-half_width, half_width):
            if (y0 - line) * (y1 - line) < 0:  # the edge crosses the band's border line
                xs.append(float(x0 + (line - y0) / (y1 - y0) * (x1 - x0)))
    if not xs:
        return None
    return min(xs), max(xs)


def rects_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex quadrilaterals (corners ``(4, 2)``) penetrate each other.

    Separating-axis test on the edge normals of both; touching is not overlapping.
    """
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        pa, pb = a @ normals.T, b @ normals.T
        if np.any((pa.max(axis=0) <= pb.min(axis=0) + TOUCH) | (pb.max(axis=0) <= pa.min(axis=0) + TOUCH)):
            return False
    return True


def point_rect_distance(point: np.ndarray, center: np.ndarray, half: np.ndarray, yaw: float) -> float:
    """Distance from a point to an oriented rectangle (0 inside it)."""
    local = (np.asarray(point, dtype=float) - center) @ rot2(yaw)
    gap = np.maximum(np.abs(local) - half, 0.0)
    return float(np.hypot(gap[0], gap[1]))
