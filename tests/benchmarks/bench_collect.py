"""Collection throughput: 1 vs 2 workers, the thesis-size run, and the physics-only floor.

Run: ``.venv/bin/python tests/benchmarks/bench_collect.py [--simulator dart|kinematic]
[--scanner-backend dart|analytic] [--settings 1000] [--probe 100] [--skip-thesis]
[--sequences default|none|a+b,c+d]``; ``--sequences`` sets ``collect.sampler.sequences``
(``default``: method=affexp's three, ``none``: the five actions only).

Prints, at the default 180 x 180 scanner and 30 x 30 grid features (35 103):

* instances/s with 1 and 2 workers on ``--probe`` settings, and their ratio;
* the wall time of ``--settings`` settings (thesis: 1 000 = 5 000 instances) on 2 workers,
  with the time the workers spent on physics, scanning, features and storage;
* the floor set by physics alone: the same settings and actions, no scan, no features,
  nothing stored, on 2 workers.

Everything is written under a temporary directory that is removed at the end.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from affexp import registry
from affexp.collection.backends import run_jobs
from affexp.collection.config import collect_settings_hash_parts, feat_key, raw_key
from affexp.collection.worker import ChunkJob, run_chunk
from affexp.data import Dataset
from affexp.data.store import chunk_plan
from affexp.recording import Recorder
from affexp.stages.collect import collect
from affexp.tracking import Tracker

ROOT = Path(__file__).parents[2]


class Capture:
    """An MlflowClient stand-in that keeps the metrics the stage logs."""

    def __init__(self) -> None:
        self.metrics: dict[str, float] = {}

    def log_batch(self, run_id: str, metrics: Any = (), params: Any = (), tags: Any = ()) -> None:
        self.metrics.update({m.key: m.value for m in metrics})

    def log_artifact(self, *args: Any, **kwargs: Any) -> None:
        pass


def configs(args: argparse.Namespace) -> tuple[dict, dict, dict]:
    collect_cfg = yaml.safe_load((ROOT / "conf/collect/default.yaml").read_text())
    collect_cfg.pop("defaults", None)
    collect_cfg["sampler"] = yaml.safe_load((ROOT / "conf/collect/sampler/coverage.yaml").read_text())
    if args.simulator == "dart":
        sim = yaml.safe_load((ROOT / "plugins/affexp-dart/affexp_dart/conf/simulator/dart.yaml").read_text())
        sim["scanner"]["backend"] = args.scanner_backend
    else:
        sim = yaml.safe_load((ROOT / "conf/simulator/kinematic.yaml").read_text())
    features = yaml.safe_load((ROOT / "conf/features/range_grid.yaml").read_text())
    if args.sequences == "default":
        method = yaml.safe_load((ROOT / "conf/method/affexp.yaml").read_text())
        collect_cfg["sampler"]["sequences"] = method["collect"]["sampler"]["sequences"]
    elif args.sequences != "none":
        collect_cfg["sampler"]["sequences"] = args.sequences.split(",")
    return collect_cfg, sim, features


def timed_collect(out: Path, collect_cfg: dict, sim: dict, features: dict, settings: int, workers: int,
                  chunk_size: int) -> dict[str, float]:
    node = {**collect_cfg, "settings": settings, "workers": workers, "chunk_size": chunk_size,
            "record_interactions": 0}
    capture = Capture()
    t = time.perf_counter()
    ds = collect(node, sim, features, 0, out, tracker=Tracker(capture, "bench"), recorder=Recorder.disabled(),
                 progress=False)
    wall = time.perf_counter() - t
    m = {k.removeprefix("collect/"): v for k, v in capture.metrics.items()}
    m.update(wall=wall, n=len(ds), rate=len(ds) / wall)
    m["disk_mb"] = sum(p.stat().st_size for p in out.rglob("*") if p.is_file()) / 1e6
    m["hash_str"] = ds.hash  # type: ignore[assignment]
    return m


def physics_floor(out: Path, collect_cfg: dict, sim: dict, features: dict, settings: int, workers: int,
                  chunk_size: int) -> tuple[float, int, float]:
    parts = collect_settings_hash_parts({**collect_cfg, "settings": settings}, sim, features, 0)
    jobs = [ChunkJob(str(out), f, c, settings, chunk_size, 0, sim, features, collect_cfg["sampler"], raw_key(parts),
                     feat_key(features), physics_only=True) for f, c in chunk_plan(settings, chunk_size)]
    t = time.perf_counter()
    results = list(run_jobs(run_chunk, jobs, backend="joblib", workers=workers))
    n = sum(sum(r.instances.values()) for r in results)
    return time.perf_counter() - t, n, sum(r.cpu_seconds for r in results)


def memory() -> str:
    """Private (anonymous) vs file-backed resident memory: memory-mapped matrices are the
    latter, which the kernel can drop at will; a copy in RAM would be the former."""
    fields = dict(line.split(":", 1) for line in Path("/proc/self/status").read_text().splitlines() if ":" in line)
    mb = {k: int(fields[k].split()[0]) / 1024 for k in ("RssAnon", "RssFile", "VmHWM") if k in fields}
    return ", ".join(f"{k} {v:.0f} MB" for k, v in mb.items())


def warm_up(job: tuple[dict, dict]) -> int:
    """Import and build the simulator and extractor once, so that timings exclude the
    one-off start-up of a worker process (imports of DART, scikit-learn, ...)."""
    sim, features = job
    registry.build("simulator", sim).close()
    registry.build("features", features)
    time.sleep(1.0)  # long enough that each worker of the pool gets one of these jobs
    return os.getpid()


def breakdown(m: dict[str, float]) -> str:
    parts = {k: m.get(f"worker_seconds/{k}", 0.0) for k in ("physics", "scan", "features", "storage")}
    total = sum(parts.values()) or 1.0
    return ", ".join(f"{k} {v:6.1f} s ({100 * v / total:4.1f} %)" for k, v in parts.items())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--simulator", default="dart" if "dart" in registry.available("simulator") else "kinematic")
    p.add_argument("--scanner-backend", default="analytic", choices=["dart", "analytic"])
    p.add_argument("--settings", type=int, default=1000)
    p.add_argument("--probe", type=int, default=100)
    p.add_argument("--chunk-size", type=int, default=25)
    p.add_argument("--skip-thesis", action="store_true")
    p.add_argument("--sequences", default="default")
    args = p.parse_args()
    collect_cfg, sim, features = configs(args)
    tmp = Path(tempfile.mkdtemp(prefix="bench_collect_"))
    label = args.simulator + (f" ({args.scanner_backend} scanner)" if args.simulator == "dart" else "")
    print(f"simulator {label}, scanner {sim['scanner'].get('rows', 180)} x {sim['scanner'].get('cols', 180)}, "
          f"grid {features['grid']}, chunk_size {args.chunk_size}, "
          f"sequences {collect_cfg['sampler'].get('sequences') or 'none'}")
    warm_up((sim, features))
    pids = set(run_jobs(warm_up, [(sim, features)] * 2, backend="joblib", workers=2))
    print(f"load average before: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores "
          f"(other jobs on the machine slow every figure below); {len(pids)} warm workers")
    try:
        probe_chunk = max(1, min(args.chunk_size, args.probe // 8))
        one = timed_collect(tmp / "w1", collect_cfg, sim, features, args.probe, 1, probe_chunk)
        two = timed_collect(tmp / "w2", collect_cfg, sim, features, args.probe, 2, probe_chunk)
        assert one["hash_str"] == two["hash_str"], "1 and 2 workers gave different datasets"
        print(f"{args.probe} settings ({int(one['n'])} instances), chunks of {probe_chunk}:")
        print(f"  1 worker : {one['rate']:7.1f} instances/s  ({one['wall']:.1f} s)   {breakdown(one)}")
        print(f"  2 workers: {two['rate']:7.1f} instances/s  ({two['wall']:.1f} s)   {breakdown(two)}")
        print(f"  scaling 2/1 workers: {two['rate'] / one['rate']:.2f}x   (same hash: yes)")
        floor_t, floor_n, floor_cpu = physics_floor(tmp / "floor", collect_cfg, sim, features, args.probe, 2,
                                                    probe_chunk)
        print(f"  physics only, 2 workers: {floor_n / floor_t:7.1f} instances/s ({floor_t:.1f} s)")
        print(f"  CPU per instance (immune to other jobs): collection {1e3 * two['worker_cpu_seconds'] / two['n']:.1f} ms,"
              f" physics only {1e3 * floor_cpu / floor_n:.1f} ms; per setting "
              f"{1e3 * two['worker_cpu_seconds'] / args.probe:.0f} ms, {two['disk_mb'] / args.probe:.2f} MB on disk")
        if not args.skip_thesis:
            big = timed_collect(tmp / "thesis", collect_cfg, sim, features, args.settings, 2, args.chunk_size)
            floor_t, floor_n, floor_cpu = physics_floor(tmp / "floor2", collect_cfg, sim, features, args.settings, 2,
                                                        args.chunk_size)
            print(f"{args.settings} settings ({int(big['n'])} instances, {int(big.get('dropped', 0))} dropped), "
                  f"2 workers:")
            print(f"  wall {big['wall']:.1f} s = {big['wall'] / 60:.2f} min  ({big['rate']:.1f} instances/s), "
                  f"dataset {big['disk_mb']:.0f} MB on disk")
            print(f"  worker time: {breakdown(big)}")
            print(f"  in the main process: manifest from the block records {big['finalize_seconds']:.1f} s")
            print(f"  physics-only floor: {floor_t:.1f} s ({floor_n / floor_t:.1f} instances/s); "
                  f"collection / floor = {big['wall'] / floor_t:.2f}x")
            per = {k: 1e3 * big.get(f"worker_seconds/{k}", 0.0) / big["n"] for k in ("physics", "scan", "features",
                                                                                     "storage")}
            print("  what remains above physics, worker ms per instance: "
                  + ", ".join(f"{k} {per[k]:.1f}" for k in ("scan", "features", "storage"))
                  + f" (physics {per['physics']:.1f}); CPU ratio collection / physics only "
                  f"{big['worker_cpu_seconds'] / big['n'] / (floor_cpu / floor_n):.2f}x")
            cpu = big["worker_cpu_seconds"]
            print(f"  CPU: collection {cpu:.0f} s ({1e3 * cpu / big['n']:.1f} ms/instance), physics only "
                  f"{floor_cpu:.0f} s ({1e3 * floor_cpu / floor_n:.1f} ms/instance); on 2 otherwise idle cores "
                  f"that is ~{cpu / 2 + big['finalize_seconds']:.0f} s and ~{floor_cpu / 2:.0f} s of wall time")
            print(f"  target 180 s: {'met' if big['wall'] < 180 else 'missed'}   "
                  f"(load average now {os.getloadavg()[0]:.1f})")
            ds = Dataset.load(tmp / "thesis")
            t = time.perf_counter()
            means = {a: np.asarray(ds.effects[ds.indices(a)]).mean(axis=0) for a in ds.manifest["counts"]}
            print(f"  reading it back: {ds.effects.shape} effects read block-wise, per-action means in "
                  f"{time.perf_counter() - t:.1f} s; main process now: {memory()} "
                  f"(one matrix is {ds.effects.nbytes / 1e6:.0f} MB; {len(means)} actions)")
            lifted = sum(1 for i in ds.indices("lift")
                         if ds.outcomes[i]["held"] is not None and ds.scenes[ds.setting[i]].crane_load is None)
            print(f"  lift instances that lifted a box: {lifted} of {len(ds.indices('lift'))}; "
                  f"scenes resampled: {ds.manifest['resamples']}")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
