"""The whole learning phase at thesis size: seconds per step and in total.

Run: ``.venv/bin/python tests/benchmarks/bench_learning.py [--dataset DIR] [--per-action N]``.
Without ``--dataset`` it learns from synthetic relation instances with the thesis' layout
(30 x 30 grid, 18-bin histograms: 35 103 features) and 1 000 instances per action (5 000 in
all), written as float32 memmaps (a collected ``--dataset`` is read block-wise from its
zarr store instead), with the default config
(k-means k = 20, ReliefF 20 per class / 1 500 features, SVM, 25 % holdout). Also prints
the model summary, the peak memory, and the time to predict a batch of 1 000 entities.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from affexp.learning.fit import STEPS, fit_affordance_model
from affexp.testing.learning import synthetic_relations, thesis_layout

CONF = Path(__file__).resolve().parents[2] / "conf"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dataset", help="a collected dataset directory instead of synthetic data")
    ap.add_argument("--per-action", type=int, default=1000)
    ap.add_argument("--clusterer", default="kmeans")
    ap.add_argument("--classifier", default="svm")
    args = ap.parse_args()
    settings = yaml.safe_load((CONF / "learn" / "default.yaml").read_text())
    clusterer = yaml.safe_load((CONF / "clusterer" / f"{args.clusterer}.yaml").read_text())
    classifier = yaml.safe_load((CONF / "classifier" / f"{args.classifier}.yaml").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        if args.dataset:
            from affexp.data import Dataset

            ds = Dataset.load(args.dataset)
            layout, entities, effects, actions, source = ds.layout, ds.entities, ds.effects, ds.actions, args.dataset
        else:
            layout = thesis_layout()
            d = synthetic_relations(layout, args.per_action, seed=0, directory=tmp)
            d["entities"].flush()
            d["effects"].flush()
            entities = np.load(Path(tmp) / "entities.npy", mmap_mode="r")
            effects = np.load(Path(tmp) / "effects.npy", mmap_mode="r")
            actions, source = d["actions"], "synthetic"
        print(f"data: {source}, {len(actions)} x {layout.n_features} float32 memmaps "
              f"(prepared in {time.perf_counter() - t:.1f} s)")
        model = fit_affordance_model(entities, effects, actions, layout, clusterer=clusterer, classifier=classifier,
                                     settings=settings, seed=0)
        rss_fit = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
        batch = np.asarray(entities[:1000])
        t = time.perf_counter()
        for a in model.actions:
            model[a].predict_ids(batch)
        t_classify = time.perf_counter() - t
        t = time.perf_counter()
        model.predict(batch)
        t_predict = time.perf_counter() - t
        t = time.perf_counter()
        model.save(Path(tmp) / "model.affexp")
        t_save = time.perf_counter() - t
        size = (Path(tmp) / "model.affexp").stat().st_size
    print(model.summary())
    print(f"\n{'step':<16} {'seconds':>8} {'share':>6}")
    for step in STEPS:
        s = model.timings[step]
        print(f"{step:<16} {s:>8.2f} {100 * s / model.timings['total']:>5.1f}%")
    print(f"{'total':<16} {model.timings['total']:>8.2f}")
    print(f"{len(batch)} entities, all 5 actions: classification {t_classify:.2f} s "
          f"({1e6 * t_classify / len(batch):.0f} us per entity); "
          f"predict() with its 10 dense B x F outputs {t_predict:.2f} s")
    print(f"save: {t_save:.2f} s, model file {size / 1e6:.1f} MB")
    print(f"peak RSS after fit {rss_fit:.2f} GB (includes the memmaps' page cache of the data written here), "
          f"after predict {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB "
          f"(5 actions x 2 dense 1000 x F outputs)")


if __name__ == "__main__":
    main()
