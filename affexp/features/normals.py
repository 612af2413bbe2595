"""Surface normals of a range image and their two angles (thesis 5.4).

How a normal is formed: every pixel's 3-D point is differenced with its neighbours
``step`` rows above and below and ``step`` columns left and right (central differences,
clamped to the image border, so one-sided there), and the normal is the cross product of
the column and the row difference, turned to face the scanner. A pixel has *no normal*
when it or any of the four neighbours has no return, when the range to a neighbour
differs by more than ``depth_jump * step`` times the nearer of the two ranges (a depth
discontinuity such as an object's silhouette against the floor behind it), or when the
differences are degenerate (zero cross product).

Why a relative jump: the floor seen at a grazing angle has range steps between rows that
grow with the range (at -5 deg elevation about 15 % per row with the default scanner), so
an absolute threshold would either cut the far floor or keep silhouettes. With the default
scanner a threshold of 0.3 per pixel never cuts the floor (its steps stay below that until
the floor passes ``max_range``; the farthest floor normals, at 5.5 m for ``step`` 1 and
4.7 m for ``step`` 2, are limited by their neighbours having no return) and cuts every
silhouette of an object more than 30 % (60 % at ``step`` 2) nearer than its background.

Angles: latitude ``phi = asin(n_z)`` in [-90, 90] deg (+90 = an upward normal, the floor
or a box top), longitude ``theta = atan2(n_y, n_x)`` in (-180, 180] deg (+-180 = a face
turned straight towards the robot, +90 = a normal pointing to the robot's left, as a wall
on its right side has). At the poles (the floor) the longitude is undefined: callers
decide what a near-vertical normal's theta means (the extractor leaves it uncounted).
"""

from __future__ import annotations

import numpy as np

#: Added to a bin coordinate before flooring: an angle that floating-point rounding puts
#: a hair below a bin edge (an analytically vertical wall's phi = -1e-15 deg) is counted
#: in the bin above, so exactly vertical surfaces land in one bin deterministically.
_EDGE_EPS = 1e-9


def _shifted(a: np.ndarray, axis: int, step: int, ahead: bool) -> np.ndarray:
    """``a`` at position ``i + step`` (``ahead``) or ``i - step`` along ``axis``, clamped to
    the border: the same values as ``np.take`` with clamped indices, made from slices
    (one copy, no index arrays)."""
    n = a.shape[axis]
    if step >= n:
        edge = np.take(a, [n - 1 if ahead else 0], axis=axis)
        return np.broadcast_to(edge, a.shape).copy()

    def sl(start: int | None, stop: int | None) -> tuple[slice, ...]:
        idx = [slice(None)] * a.ndim
        idx[axis] = slice(start, stop)
        return tuple(idx)

    out = np.empty_like(a)
    if ahead:  # out[i] = a[min(i + step, n - 1)]
        out[sl(None, n - step)] = a[sl(step, None)]
        out[sl(n - step, None)] = a[sl(n - 1, n)]
    else:  # out[i] = a[max(i - step, 0)]
        out[sl(step, None)] = a[sl(None, n - step)]
        out[sl(None, step)] = a[sl(0, 1)]
    return out


def _central_diff(a: np.ndarray, axis: int, step: int) -> np.ndarray:
    """``a[i+step] - a[i-step]`` along ``axis``, clamped to the border (one-sided there).
    Subtracts slices straight into the result (no shifted copies)."""
    n = a.shape[axis]
    if 2 * step >= n:
        return _shifted(a, axis, step, True) - _shifted(a, axis, step, False)

    def sl(start: int | None, stop: int | None) -> tuple[slice, ...]:
        idx = [slice(None)] * a.ndim
        idx[axis] = slice(start, stop)
        return tuple(idx)

    out = np.empty_like(a)
    np.subtract(a[sl(2 * step, None)], a[sl(None, n - 2 * step)], out=out[sl(step, n - step)])
    np.subtract(a[sl(step, 2 * step)], a[sl(0, 1)], out=out[sl(None, step)])
    np.subtract(a[sl(n - 1, n)], a[sl(n - 2 * step, n - step)], out=out[sl(n - step, None)])
    return out


def _neighbour_ok(ranges: np.ndarray, valid: np.ndarray, axis: int, step: int, depth_jump: float) -> np.ndarray:
    """Both neighbours along ``axis`` return and neither jumps in range from the pixel."""
    ok = np.ones_like(valid)
    limit = depth_jump * step
    for ahead in (False, True):
        nb_r = _shifted(ranges, axis, step, ahead)
        ok &= _shifted(valid, axis, step, ahead)
        ok &= np.abs(nb_r - ranges) <= limit * np.minimum(nb_r, ranges)
    return ok


Normals = tuple[np.ndarray, np.ndarray, np.ndarray]


def surface_normals(ranges: np.ndarray, elevation: np.ndarray, azimuth: np.ndarray, valid: np.ndarray,
                    depth_jump: float, step: int = 1) -> tuple[Normals, np.ndarray]:
    """Unit normals facing the scanner, as ``(n_x, n_y, n_z)``, and the mask of pixels that have one.

    ``ranges`` and ``valid`` are ``N x H x W`` (no-return pixels may hold any finite
    value; ``valid`` masks them); ``elevation`` is ``N x H`` and ``azimuth`` ``N x W``
    (radians); ``step`` is the neighbour distance in pixels. Each component is
    ``N x H x W``, zero where there is no normal.
    """
    cos_el = np.cos(elevation)[:, :, None]
    ray = (cos_el * np.cos(azimuth)[:, None, :], cos_el * np.sin(azimuth)[:, None, :],
           np.broadcast_to(np.sin(elevation)[:, :, None], ranges.shape))
    points = [ranges * d for d in ray]
    dr = [_central_diff(p, 1, step) for p in points]
    dc = [_central_diff(p, 2, step) for p in points]
    # cross product dc x dr; written with in-place operations (the same arithmetic as
    # ``dc[1] * dr[2] - dc[2] * dr[1]`` and so on, without the temporaries)
    n = []
    for i, j in ((1, 2), (2, 0), (0, 1)):
        c = dc[i] * dr[j]
        c -= dc[j] * dr[i]
        n.append(c)

    ok = valid & _neighbour_ok(ranges, valid, 1, step, depth_jump)
    ok &= _neighbour_ok(ranges, valid, 2, step, depth_jump)
    norm = n[0] * n[0]
    norm += n[1] * n[1]
    norm += n[2] * n[2]
    np.sqrt(norm, out=norm)
    ok &= norm > 0
    # Face the scanner: the ray runs from the scanner to the point, so n . ray < 0.
    facing = n[0] * ray[0]
    facing += n[1] * ray[1]
    facing += n[2] * ray[2]
    scale = np.where(ok, np.where(facing > 0, -1.0, 1.0) / np.where(ok, norm, 1.0), 0.0)
    for c in n:
        c *= scale
    return (n[0], n[1], n[2]), ok


def normal_angles(normals: Normals) -> tuple[np.ndarray, np.ndarray]:
    """Latitude ``phi`` and longitude ``theta`` of unit normals ``(n_x, n_y, n_z)``, in degrees."""
    n_x, n_y, n_z = normals
    phi = np.degrees(np.arcsin(np.clip(n_z, -1.0, 1.0)))
    theta = np.degrees(np.arctan2(n_y, n_x))
    return phi, theta


def phi_bin(phi: np.ndarray, bins: int) -> np.ndarray:
    """Bin of a latitude: bins of ``180 / bins`` deg *centred* on ``-90 + k * 180 / bins``.

    Centred so that the two most common surfaces sit in the middle of a bin, not on an
    edge where sensor noise would flip their normals from scan to scan: a vertical face
    (phi = 0) is bin ``bins/2`` for an even count, and the floor (phi = +90) is the last
    bin, which therefore covers the top one and a half bin widths (bin 0 the bottom half
    width, where only the underside of a hanging load is seen).
    """
    width = 180.0 / bins
    return np.clip(np.floor((phi + 90.0) / width + 0.5 + _EDGE_EPS), 0, bins - 1).astype(np.int64)


def smooth_ranges(ranges: np.ndarray, valid: np.ndarray, size: int, depth_jump: float) -> np.ndarray:
    """``size x size`` mean of the ranges where the window is one continuous surface.

    The thesis down-scales its range images "to reduce the noise" (5.4). Averaging ranges
    before differencing them divides the range noise by ``size`` and so the noise of the
    normals, which otherwise dominates near surfaces (at 30 cm, 1 deg between rays is 5 mm,
    comparable to the 2.5 mm noise): without it a third of all histogram features "change"
    in lift instances that change nothing. A window that holds a no-return pixel or spans
    a depth jump larger than ``depth_jump`` times its nearest range keeps the raw range, so
    silhouettes are not blurred. ``ranges``/``valid`` are ``N x H x W``.
    """
    if size <= 1:
        return ranges
    from scipy.ndimage import maximum_filter, minimum_filter, uniform_filter

    win = (1, size, size)
    mean = uniform_filter(ranges, size=win, mode="nearest")
    all_valid = minimum_filter(valid.astype(np.uint8), size=win, mode="nearest").astype(bool)
    lo = minimum_filter(ranges, size=win, mode="nearest")
    hi = maximum_filter(ranges, size=win, mode="nearest")
    smooth_ok = all_valid & (hi - lo <= depth_jump * lo)
    return np.where(smooth_ok, mean, ranges)


def theta_bin(theta: np.ndarray, bins: int) -> np.ndarray:
    """Bin of a longitude: ``bins`` equal bins *centred* on ``-180 + k * 360 / bins``.

    Centred so that a face turned straight towards the robot (theta = +-180, where
    ``atan2`` flips sign with the sign of a zero) is one bin, bin 0, and not split
    between the first and the last; theta = 0 is bin ``bins/2`` for an even count.
    """
    width = 360.0 / bins
    return (np.floor((theta + 180.0) / width + 0.5 + _EDGE_EPS).astype(np.int64)) % bins
