"""Neighbour queries of ``effect_predictor=neighbors``: the float64 copy of the training
inputs made once per process against at every query (the way before). Prints figures.

    .venv/bin/python tests/benchmarks/bench_neighbors.py [--model model.affexp] [--repeats 50]

Every predicted step of a search and every replay of the plan check asks
``NeighborEffects.neighbors`` for the nearest training instances; it used to convert the
action's float32 training matrix (1 000 x 1 500 at thesis size) to float64 on each call.
Per action and batch size (1, 8, 64 entities: one node, a small and a large expansion
batch): the best time per query both ways and their ratio, whether both give the same
neighbours, the memory the copies keep, and peak RSS.
"""

from __future__ import annotations

import argparse

import numpy as np

from affexp.learning import effect_predictors
from bench_planning import peak_rss_mb
from bench_plan_check import load_model
from timing import best_of


class _NoCache(dict):
    """A stand-in for the per-process cache that never keeps anything (the old behaviour)."""

    def get(self, key, default=None):  # type: ignore[no-untyped-def]
        return None

    def __setitem__(self, key, value) -> None:  # type: ignore[no-untyped-def]
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model")
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    model = load_model(args.model)
    rng = np.random.default_rng(0)
    kept = 0
    print(f"{'action':13s} {'train':>11s} {'batch':>5s} {'per call':>9s} {'cached':>9s} ratio  same")
    for action, m in model.models.items():
        ep = m.effect_predictor
        n, d = ep.train_.shape
        for batch in (1, 8, 64):
            rows = rng.integers(0, n, batch)
            # training entities with a little noise: realistic distances, no exact matches
            X = np.zeros((batch, ep.inputs_.size))
            X[:, ep.space_pos_] = ep.train_[rows] / np.where(ep.scale_ > 0, ep.scale_, 1.0) + ep.mean_
            X[:, ep.space_pos_] += rng.normal(0, 0.01, (batch, d))
            ids = ep.labels_[rows]
            cache = effect_predictors._TRAIN64
            try:
                effect_predictors._TRAIN64 = _NoCache()
                old = best_of(lambda: ep.neighbors(X, ids), args.repeats)
                want = ep.neighbors(X, ids)
            finally:
                effect_predictors._TRAIN64 = cache
            ep.neighbors(X, ids)   # the first query makes the copy
            new = best_of(lambda: ep.neighbors(X, ids), args.repeats)
            got = ep.neighbors(X, ids)
            same = np.array_equal(got[0], want[0]) and np.allclose(got[1], want[1])
            print(f"{action:13s} {n:5d}x{d:<5d} {batch:5d} {old * 1e3:7.2f}ms {new * 1e3:7.2f}ms "
                  f"{old / new:5.1f}x {'yes' if same else 'NO'}")
        kept += n * d * 8
    print(f"float64 copies kept: {kept / 1e6:.0f} MB for {len(model.models)} actions; peak RSS {peak_rss_mb():.0f} MB")


if __name__ == "__main__":
    main()
