"""What checking a dataset on every load costs (issue 16): ``Dataset.load`` checks every
stored file against its recorded size and CRC-32 and every block record against the
manifest, always. Compared with the same load checking sizes only (what a load did before)
and with ``Dataset.verify`` (re-read and re-hash everything), and with reading the whole
entity matrix once (what the learn stage does after a load anyway).

Run: ``.venv/bin/python tests/benchmarks/bench_dataset_verify.py [--instances N]``. The data
are synthetic relation instances with the thesis' layout (35 103 features); prints the
store's disk size, the best time of 5 for each way, ratios to the size-only load, and the
peak RSS.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
from pathlib import Path
from unittest import mock

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import best_of  # noqa: E402

from affexp.data import Dataset  # noqa: E402
from affexp.data import blocks  # noqa: E402 - the size-only check, for comparison
from affexp.testing.learning import synthetic_relations, thesis_layout  # noqa: E402


def _disk_mb(root: Path) -> float:
    return sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instances", type=int, default=200, help="relation instances per action (5 actions)")
    args = ap.parse_args()
    layout = thesis_layout()
    d = synthetic_relations(layout, args.instances, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "d"
        ds = Dataset.from_arrays(root, layout, d["entities"], d["effects"], d["actions"])
        print(f"dataset {ds.hash[:16]}: {len(ds)} instances x {layout.n_features} features, "
              f"{_disk_mb(root):.1f} MB on disk; load {os.getloadavg()[0]:.1f}")
        original = blocks.check_files

        def load_sizes_only() -> Dataset:
            with mock.patch("affexp.data.dataset.check_files", lambda r, rec, deep: original(r, rec, False)):
                return Dataset.load(root)

        t_size = best_of(load_sizes_only, 5)
        t_load = best_of(lambda: Dataset.load(root), 5)
        t_read = best_of(lambda: np.asarray(Dataset.load(root).entities[:]), 5)
        t_verify = best_of(lambda: Dataset.load(root).verify(), 3)
        for name, t in [("load, sizes only (before)", t_size), ("load, CRC-32 of every file (now)", t_load),
                        ("load + read all entities", t_read), ("load + verify (re-hash)", t_verify)]:
            print(f"  {name:34s} {t * 1000:9.1f} ms  x{t / t_size:6.2f}")
        mb = _disk_mb(root)
        print(f"  CRC-32 check: {(t_load - t_size) * 1000:.1f} ms for {mb:.1f} MB "
              f"({(t_load - t_size) / mb * 1000:.2f} ms/MB)")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
