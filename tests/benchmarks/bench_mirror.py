"""``learn.mirror``: reading mirrored instances on demand against materialising them. Prints figures.

    .venv/bin/python tests/benchmarks/bench_mirror.py [--dataset runs/cache/collect/<key>] [--repeats 3]

Learning reads one action's rows and the columns a step needs (:func:`read_block`). With the
turns mirrored, a turn's rows are its own instances and the other turn's, mirrored:
:class:`~affexp.learning.mirror.MirroredRows` reads those from the dataset with the mirrored
column indices. The naive way materialises the mirrored instances (every column of the other
turn's rows, permuted), then picks the columns. Per read - the 2 %-rule's full-width pass,
and a 1 500-column block (ReliefF's features: the classifier's and the neighbours' inputs) -
the best time both ways, their ratio, whether they agree, and the memory each holds.
Without ``--dataset``: the newest dataset under runs/cache/collect.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from affexp.data.dataset import Dataset
from affexp.data.matrix import read_block
from affexp.features.mirror import mirror_map
from affexp.learning.mirror import with_mirrors
from bench_planning import peak_rss_mb
from timing import timed

TURNS = ["turn-left", "turn-right"]


def newest_dataset() -> Path:
    found = sorted(Path("runs/cache/collect").glob("*/COMPLETE"), key=lambda p: p.stat().st_mtime)
    if not found:
        raise SystemExit("no dataset under runs/cache/collect: run the collect stage first (./run.sh)")
    return found[-1].parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    root = Path(args.dataset) if args.dataset else newest_dataset()
    data = Dataset.load(root)
    layout = data.layout
    actions = np.asarray(data.actions).astype(str)
    entities, _, all_actions, mirrored = with_mirrors(data.entities, data.effects, actions, layout, TURNS)
    perm, sign = mirror_map(layout)
    rows = np.flatnonzero(all_actions == "turn-left")
    own, mirrors = rows[~mirrored[rows]], rows[mirrored[rows]]
    sources = entities.source[mirrors - entities.n_base]
    cols = np.sort(np.random.default_rng(0).choice(layout.n_features, 1500, replace=False))
    print(f"dataset {root}: {len(actions)} instances, {layout.n_features} features; turn-left: "
          f"{len(own)} own + {len(mirrors)} mirrored turn-right instances")
    print(f"{'read':24s} {'on demand':>10s} {'materialised':>13s} {'ratio':>6s} {'held (MB) on demand / materialised':>36s} same")
    for label, c in (("all columns (2 % rule)", None), ("1 500 columns (ReliefF)", cols)):
        lazy, t_lazy = timed(lambda: read_block(entities, rows, c), args.repeats)

        def materialised() -> np.ndarray:
            full = read_block(data.entities, sources)[:, perm] * sign.astype(np.float32)   # every column, mirrored
            mine = read_block(data.entities, own, c)
            return np.concatenate([mine, full if c is None else full[:, c]])

        naive, t_naive = timed(materialised, args.repeats)
        held_lazy = lazy.nbytes / 2**20
        held_naive = (len(sources) * layout.n_features * 4 + naive.nbytes) / 2**20
        print(f"{label:24s} {t_lazy:9.2f}s {t_naive:12.2f}s {t_naive / t_lazy:5.1f}x "
              f"{held_lazy:17.0f} / {held_naive:<17.0f} {np.array_equal(lazy, naive)}")
    print(f"peak RSS {peak_rss_mb():.0f} MB; disk: nothing written (the mirrors are never stored)")


if __name__ == "__main__":
    main()
