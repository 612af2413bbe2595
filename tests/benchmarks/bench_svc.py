"""Is affexp's BLAS batch prediction for the default classifier worth keeping over sklearn's SVC?

Run: ``.venv/bin/python tests/benchmarks/bench_svc.py [--classes 20] [--train 1000] [--features 1500]``.
Fits ``classifier=svm`` (StandardScaler -> RBF SVC) at thesis size - 1000 instances of one
action, 1500 ReliefF-selected entity features, 20 effect classes - and times
``clf.predict`` (libsvm, one entity at a time inside) against
:func:`affexp.learning.svc_fast.fast_predict` on batches of the sizes batched
breadth-first search classifies (1 state, one depth's frontier, thousands of states).
Prints seconds per batch, microseconds per entity, the ratio, whether the labels agree,
and the peak RSS.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

import numpy as np

from affexp.learning.classifiers import svm
from affexp.learning.svc_fast import fast_predict


def _time(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--classes", type=int, default=20)
    ap.add_argument("--train", type=int, default=1000)
    ap.add_argument("--features", type=int, default=1500)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    y = rng.integers(0, args.classes, args.train)
    centres = rng.normal(size=(args.classes, args.features))
    X = centres[y] * 0.3 + rng.normal(size=(args.train, args.features))
    t = time.perf_counter()
    clf = svm().fit(X, y)
    fit_s = time.perf_counter() - t
    n_sv = int(clf[-1].support_vectors_.shape[0])
    print(f"fit: {args.train} x {args.features}, {args.classes} classes, {n_sv} support vectors, {fit_s:.2f} s")
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (2 cores)")
    print(f"{'batch':>6} {'sklearn s':>10} {'fast s':>9} {'sklearn us/ent':>15} {'fast us/ent':>12} {'ratio':>6} same")
    for batch in (1, 16, 256, 2048):
        T = centres[rng.integers(0, args.classes, batch)] * 0.3 + rng.normal(size=(batch, args.features))
        repeat = 5 if batch <= 256 else 2
        ref = _time(lambda: clf.predict(T), repeat)
        fast = _time(lambda: fast_predict(clf, T), repeat)
        same = bool(np.array_equal(clf.predict(T), fast_predict(clf, T)))
        print(f"{batch:>6} {ref:>10.4f} {fast:>9.4f} {1e6 * ref / batch:>15.0f} {1e6 * fast / batch:>12.0f} "
              f"{ref / fast:>6.1f} {same}")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB")


if __name__ == "__main__":
    main()
