"""Our vectorised ReliefF against skrebate.ReliefF: seconds and the speed-up ratio.

Run: ``.venv/bin/python tests/benchmarks/bench_relieff.py [--full]``. The data are the
thesis' ReliefF input: 20 classes x 20 samples = 400 instances, continuous features
(uniform noise, so skrebate treats every feature as continuous like we do). skrebate's
scoring costs one Python call per (instance, feature), so its time is a fixed part plus
a part linear in the number of features; it is timed on 1 000 and 2 000 features and
extrapolated along that line to the thesis' 35 103 (``--full`` times it there too: about 10 minutes). Weights are compared on
every size that both ran.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from affexp.learning.relieff import relieff_weights

N_CLASSES, PER_CLASS, K, THESIS_F = 20, 20, 10, 35_103


def data(f: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    y = np.repeat(np.arange(N_CLASSES), PER_CLASS)
    X = rng.random((len(y), f), dtype=np.float32)
    X[:, : f // 10] += 0.5 * (y[:, None] % 3)  # a tenth of the features tell classes apart
    return X, y


def ours(X: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    t = time.perf_counter()
    w = relieff_weights(X, y, K)
    return time.perf_counter() - t, w


def theirs(X: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray]:
    from skrebate import ReliefF

    t = time.perf_counter()
    est = ReliefF(n_neighbors=K, n_features_to_select=10, label_type="multiclass", n_jobs=1).fit(X.astype(np.float64), y)
    return time.perf_counter() - t, est.feature_importances_


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--full", action="store_true", help="also time skrebate on 400 x 35 103 (~10 min)")
    args = ap.parse_args()
    sizes = [1000, 2000] + ([THESIS_F] if args.full else [])
    times = []
    print(f"{'features':>9} {'ours s':>8} {'skrebate s':>11} {'ratio':>7} {'max |dw|':>9}")
    for f in sizes:
        X, y = data(f)
        t_ours, w_ours = ours(X, y)
        t_ref, w_ref = theirs(X, y)
        times.append(t_ref)
        print(f"{f:>9} {t_ours:>8.2f} {t_ref:>11.1f} {t_ref / t_ours:>7.0f} {np.abs(w_ours - w_ref).max():>9.1e}")
    if args.full:
        return
    X, y = data(THESIS_F)
    t_ours, _ = ours(X, y)
    # skrebate = fixed part (distances, neighbours) + per-feature scoring: a line through two sizes.
    slope = (times[1] - times[0]) / (sizes[1] - sizes[0])
    est = times[0] + slope * (THESIS_F - sizes[0])
    print(f"400 x {THESIS_F}: ours {t_ours:.1f} s; skrebate extrapolated {est:.0f} s "
          f"({est / 60:.1f} min) -> ratio {est / t_ours:.0f}x (run with --full to time skrebate there)")


if __name__ == "__main__":
    main()
