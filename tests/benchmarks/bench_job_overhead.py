"""What every job pays besides its work: the learn stage's figures and the interpreter's exit.

Run: ``.venv/bin/python tests/benchmarks/bench_job_overhead.py [--per-action N] [--repeats R]``.

* Figures: the learn stage logs ``relevant_cells`` (effect and entity) and ``effect_classes``
  for every action. affexp draws each as tiles of one image on one axes; the naive way,
  timed here beside it, is one matplotlib axes per tile (what affexp did before): the same
  panels, each axes costing ~35 ms to build and draw. Both are built and saved as PNG.
* Garbage collection during a job: a ``debug=kinematic`` collect + learn job (in a temporary
  folder) with affexp's thresholds (``gc.set_threshold(200_000, 30, 30)``, as mypy does) and
  with Python's defaults (700, 10, 10); the time spent in collections, counted by
  ``gc.callbacks``, and the job's peak RSS.
* Exit: a process that imported what a job imports (Hydra, MLflow, scikit-learn, affexp's
  stages) and then ends, with and without ``gc.freeze()`` before the end (what ``affexp``'s
  command does): Python's module teardown runs full garbage collections over every object.

Prints best-of-``R`` wall times, the ratios, and peak RSS.
"""

from __future__ import annotations

import argparse
import io
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import best_of  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "conf"


def _model(per_action: int):
    from affexp.learning.fit import fit_affordance_model
    from affexp.testing.learning import synthetic_relations, thesis_layout

    layout = thesis_layout()
    d = synthetic_relations(layout, per_action, seed=0)
    settings = yaml.safe_load((CONF / "learn" / "default.yaml").read_text())
    return fit_affordance_model(d["entities"], d["effects"], d["actions"], layout,
                                clusterer=yaml.safe_load((CONF / "clusterer" / "kmeans.yaml").read_text()),
                                classifier=yaml.safe_load((CONF / "classifier" / "svm.yaml").read_text()),
                                settings=settings, seed=0), d


def _png(fig) -> int:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return len(buf.getvalue())


def _per_axes_relevant_cells(model, which: str):
    """The naive way: one axes per (action, grid kind) tile."""
    import matplotlib.pyplot as plt

    from affexp.learning.figures import _grid_kinds

    kinds = _grid_kinds(model)
    fig, axes = plt.subplots(len(model.actions), len(kinds), squeeze=False,
                             figsize=(2.2 * len(kinds), 2.2 * len(model.actions)))
    for r, a in enumerate(model.actions):
        mask = np.zeros(model.layout.n_features)
        mask[model[a].relevant_effect if which == "effect" else model[a].relevant_entity] = 1.0
        for c, kind in enumerate(kinds):
            grid = model.layout.grid(kind, mask)
            axes[r, c].imshow(grid.reshape(grid.shape[:2] + (-1,)).mean(axis=2), cmap="Greys", vmin=0, vmax=1)
            axes[r, c].set_xticks([])
            axes[r, c].set_yticks([])
    fig.tight_layout()
    return fig


def _per_axes_effect_classes(model, action: str, positions):
    """The naive way: one axes per (class, column) panel."""
    import matplotlib.pyplot as plt

    from affexp.learning.figures import largest_classes

    m = model[action]
    classes = largest_classes(model, action)
    fig, axes = plt.subplots(len(classes), 3, squeeze=False, figsize=(7.2, 2.4 * len(classes)))
    for r, k in enumerate(classes):
        pos = positions[m.rows[m.labels == k]]
        axes[r, 0].scatter(pos[:, 1], pos[:, 0], s=12, facecolors="none", edgecolors="k")
        for j, proto in enumerate((m.prototypes_mean, m.prototypes_medoid)):
            dense = np.zeros(model.layout.n_features)
            dense[m.relevant_effect] = proto[k]
            axes[r, 1 + j].imshow(model.layout.grid("scan.mean", dense), cmap="gray_r")
            axes[r, 1 + j].set_xticks([])
            axes[r, 1 + j].set_yticks([])
    fig.tight_layout()
    return fig


def _figures(model, positions, tiled: bool) -> int:
    from affexp.learning import figures

    size = 0
    for which in ("effect", "entity"):
        size += _png(figures.relevant_cells(model, which) if tiled else _per_axes_relevant_cells(model, which))
    for a in model.actions:
        size += _png(figures.effect_classes(model, a, positions=positions) if tiled
                     else _per_axes_effect_classes(model, a, positions))
    return size


EXIT_PROGRAM = """
import gc, sys, time
import hydra, mlflow, mlflow.pyfunc, sklearn.svm, sklearn.cluster, matplotlib.pyplot
from mlflow.tracking import MlflowClient
import affexp.app, affexp.stages.collect, affexp.stages.learn, affexp.stages.evaluate
if sys.argv[1] == "freeze":
    gc.freeze()
print(len(sys.modules), flush=True)
"""


JOB_PROGRAM = """
import gc, json, os, sys, time
spent, begun, counts = [0.0], [0.0], [0, 0, 0]
def watch(phase, info):
    if phase == "start":
        begun[0] = time.perf_counter()
    else:
        spent[0] += time.perf_counter() - begun[0]
        counts[info["generation"]] += 1
gc.callbacks.append(watch)
if sys.argv[1] == "default":
    gc.set_threshold = lambda *a: None  # keep Python's (700, 10, 10)
from affexp.cli import main
code = main(["debug=kinematic", "stages=[collect,learn]", "recording.enabled=false"])
# VmHWM, not ru_maxrss: Linux carries ru_maxrss over from the parent across fork and exec
hwm = next(ln for ln in open("/proc/self/status") if ln.startswith("VmHWM:"))
print(json.dumps({"code": code, "gc_s": spent[0], "collections": counts, "rss_mb": int(hwm.split()[1]) / 1e3}))
"""


def _job_gc(mode: str) -> dict:
    """GC seconds, collections per generation and peak RSS of one small job (fresh folder)."""
    import json
    import os
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "AFFEXP_CACHE": str(Path(tmp) / "cache")}
        env.pop("MLFLOW_TRACKING_URI", None)
        out = subprocess.run([sys.executable, "-c", JOB_PROGRAM, mode], cwd=tmp, env=env, capture_output=True,
                             text=True, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["code"] == 0, out.stderr[-2000:]
    return result


def _exit_time(mode: str) -> tuple[float, int]:
    """Seconds from the last line printed to the process' end, and how many modules it held."""
    proc = subprocess.Popen([sys.executable, "-c", EXIT_PROGRAM, mode], stdout=subprocess.PIPE, text=True)
    modules = int(proc.stdout.readline())
    start = time.perf_counter()
    proc.wait()
    return time.perf_counter() - start, modules


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--per-action", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    model, d = _model(args.per_action)
    positions = np.random.default_rng(0).random((len(d["actions"]), 2))
    _figures(model, positions, tiled=True)  # matplotlib's first use (imports, font cache) outside the timing
    tiled = best_of(lambda: _figures(model, positions, tiled=True), args.repeats)
    naive = best_of(lambda: _figures(model, positions, tiled=False), args.repeats)
    n = 2 + len(model.actions)
    print(f"learn-stage figures ({n} figures, {len(model.actions)} actions, {model.layout.n_features} features)")
    print(f"  tiles on one axes     {tiled:6.2f} s")
    print(f"  one axes per tile     {naive:6.2f} s   ({naive / tiled:.1f}x affexp's)")
    print("garbage collection in a debug=kinematic collect + learn job")
    for mode, label in (("affexp", "gc.set_threshold(200_000, 30, 30)"), ("default", "Python's (700, 10, 10)")):
        runs = [_job_gc(mode) for _ in range(args.repeats)]
        best = min(runs, key=lambda r: r["gc_s"])
        print(f"  {label:<34} {best['gc_s']:5.2f} s in {best['collections']} collections, "
              f"peak RSS {max(r['rss_mb'] for r in runs):.0f} MB")
    plain = min(_exit_time("plain") for _ in range(args.repeats))
    frozen, modules = min(_exit_time("freeze") for _ in range(args.repeats))
    print(f"interpreter exit after a job's imports ({modules} modules)")
    print(f"  gc.freeze() first     {frozen:6.2f} s")
    print(f"  plain exit            {plain[0]:6.2f} s   ({plain[0] / frozen:.1f}x)")
    print(f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB (this process; disk: none)")


if __name__ == "__main__":
    main()
