"""Time per scan of the range-grid extractor against a straightforward per-cell loop.

Run: ``.venv/bin/python tests/benchmarks/bench_features.py [n_scans]``. Prints ms per
180 x 180 scan for the vectorised extractor (batched and one scan at a time), for the
per-cell loop below (the naive way, kept only here), their ratio, and checks that both
give the same features.
"""

from __future__ import annotations

import sys

import numpy as np

from affexp.features.range_grid import RangeGridExtractor
from affexp.testing.features import synthetic_observation
from affexp.types import Observation
from timing import best_of


def naive_features(ex: RangeGridExtractor, obs: Observation) -> np.ndarray:
    """The same features, pixel by pixel and cell by cell, the way one would first write them
    (downscale 1)."""
    rows, cols = ex.grid
    step, jump, pole = ex.normal_step, ex.depth_jump, ex.pole_deg
    max_range = obs.max_range
    r_all = np.asarray(obs.ranges, dtype=np.float64)
    valid_all = np.isfinite(r_all) & (r_all > 0) & (r_all < max_range)
    r_all = np.where(valid_all, r_all, max_range)
    height, width = r_all.shape
    h, w = height // rows, width // cols
    dirs = obs.ray_directions()
    k = ex.smooth // 2
    r_s = r_all.copy()  # edge-aware window mean, pixel by pixel
    for y in range(height):
        for x in range(width):
            # the border is clamped ("nearest"): the window repeats edge pixels
            ys = np.clip(np.arange(y - k, y + k + 1), 0, height - 1)
            xs = np.clip(np.arange(x - k, x + k + 1), 0, width - 1)
            rw, vw = r_all[np.ix_(ys, xs)], valid_all[np.ix_(ys, xs)]
            if vw.all() and rw.max() - rw.min() <= jump * rw.min():
                r_s[y, x] = rw.mean()
    pts = r_s[..., None] * dirs
    d_min, d_max, d_mean = (np.zeros((rows, cols)) for _ in range(3))
    phi_h = np.zeros((rows, cols, ex.phi_bins))
    theta_h = np.zeros((rows, cols, ex.theta_bins))
    for i in range(rows):
        for j in range(cols):
            rr = np.arange(i * h, (i + 1) * h)[:, None]
            cc = np.arange(j * w, (j + 1) * w)[None, :]
            cell = r_all[rr, cc]
            d_min[i, j], d_max[i, j], d_mean[i, j] = cell.min(), cell.max(), cell.mean()
            up, down = np.maximum(rr - step, 0), np.minimum(rr + step, height - 1)
            left, right = np.maximum(cc - step, 0), np.minimum(cc + step, width - 1)
            n = np.cross(pts[rr, right] - pts[rr, left], pts[down, cc] - pts[up, cc])
            ok = valid_all[rr, cc].copy()
            for nr, nc in ((up, cc), (down, cc), (rr, left), (rr, right)):
                nb = r_all[nr, nc]
                ok &= valid_all[nr, nc] & (np.abs(nb - cell) <= jump * step * np.minimum(nb, cell))
            norm = np.linalg.norm(n, axis=-1)
            ok &= norm > 0
            if ok.sum() < ex.min_normals:
                continue
            n = n[ok] / norm[ok][:, None]
            n[np.einsum("ij,ij->i", n, dirs[rr, cc][ok]) > 0] *= -1
            phi = np.degrees(np.arcsin(np.clip(n[:, 2], -1, 1)))
            theta = np.degrees(np.arctan2(n[:, 1], n[:, 0]))
            # Bins centred on -90 + k * width; the last one reaches up to +90.
            width_p = 180 / ex.phi_bins
            edges = -90 + width_p * (np.arange(ex.phi_bins + 1) - 0.5)
            edges[0], edges[-1] = -91.0, 91.0
            phi_h[i, j] = np.histogram(phi + 1e-7, bins=edges)[0] / len(n)
            t = theta[np.abs(phi) <= 90 - pole]
            # Bins centred on -180 + k * width: shift by half a bin and wrap.
            width_t = 360 / ex.theta_bins
            t = np.mod(t + 180 + width_t / 2 + 1e-7, 360) - 180
            theta_h[i, j] = np.histogram(t, bins=ex.theta_bins, range=(-180, 180))[0] / len(n)
    scalars = [obs.translation, obs.rotation, obs.tension]
    return np.concatenate([d_min.ravel(), d_max.ravel(), d_mean.ravel(), phi_h.ravel(), theta_h.ravel(),
                           scalars]).astype(np.float32)


def main(n_scans: int = 32) -> None:
    scans = [synthetic_observation(wall=2.0 + 0.05 * i, box=((0.8, -0.3, 0.0), (1.2, 0.1 + 0.01 * i, 0.3)),
                                   noise_sigma=0.0025, seed=i) for i in range(n_scans)]
    ex = RangeGridExtractor().fit(scans)
    ex.transform(scans[:2])  # warm up
    batched = best_of(lambda: ex.transform(scans), 3) / n_scans
    single = best_of(lambda: [ex.transform([s]) for s in scans], 3) / n_scans
    n_naive = min(4, n_scans)
    naive = best_of(lambda: [naive_features(ex, s) for s in scans[:n_naive]], 1) / n_naive

    X = ex.transform(scans[:n_naive])
    ref = np.stack([naive_features(ex, s) for s in scans[:n_naive]])
    err = float(np.abs(X - ref).max())
    print(f"range_grid default layout ({ex.n_features_out_} features, 180 x 180 scans, {n_scans} scans)")
    print(f"  vectorised, batch of {n_scans}: {batched * 1e3:8.2f} ms/scan")
    print(f"  vectorised, one at a time : {single * 1e3:8.2f} ms/scan")
    print(f"  per-cell loop (naive)     : {naive * 1e3:8.2f} ms/scan")
    print(f"  speed-up batch / naive    : {naive / batched:8.1f} x")
    print(f"  speed-up single / naive   : {naive / single:8.1f} x")
    print(f"  max |vectorised - naive|  : {err:.2e}")
    if err > 1e-5:
        raise SystemExit("the vectorised and the naive features disagree")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 32)
