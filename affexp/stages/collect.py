"""The interaction phase (thesis 6.1) as a resumable, parallel stage.

``collect`` fills the zarr store under ``out_dir`` block by block (consecutive settings,
each block written by one worker and then marked done by its block record); blocks
already there and intact are kept, damaged ones are reported by name and collected
again, and the finished dataset is identical (same hash) whatever the number of workers,
the backend or interruptions. The block size is fixed when the store is created: a
resumed run keeps it whatever ``collect.chunk_size`` says. A lock file serialises jobs that share
``out_dir`` (a sweep sharing the cache): the second one waits, then loads.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from affexp.collection.backends import run_jobs
from affexp.collection.config import (
    CollectConfig, check_seed, collect_settings_hash_parts, feat_key, plain, raw_key,
)
from affexp.collection.interaction import Timings
from affexp.collection.replay import record_interactions
from affexp.collection.worker import (
    ChunkJob, ChunkResult, ReextractJob, land_chunk, run_chunk, run_reextract, ship_chunk,
)
from affexp.cluster import ClusterLost
from affexp.data import arrays
from affexp.data.blocks import block_path, check_block
from affexp.data.dataset import Dataset
from affexp.data.store import MANIFEST, chunk_plan, finalize, read_manifest, remove_partial_files
from affexp.errors import DataError
from affexp.files import file_lock
from affexp.progress import Progress
from affexp.recording import Recorder
from affexp.stages.cache import COMPLETE, is_complete, mark_complete
from affexp.tracking import Tracker

__all__ = ["collect", "collect_settings_hash_parts", "reextract_features"]

log = logging.getLogger(__name__)


def _locked(out_dir: Path) -> contextlib.AbstractContextManager[None]:
    """Exclusive use of ``out_dir`` while writing it. Its own file, not ``stage_lock``'s
    ``.lock``: a caller holding that one in this process must not deadlock against us."""
    return file_lock(out_dir / ".collect.lock", waiting=f"another job is writing {out_dir}; waiting for it")


def _cached(out_dir: Path) -> Dataset | None:
    """The finished dataset in ``out_dir``, if there is one and it is intact. A damaged one
    (a file that fails its CRC-32, an edited block record) is not reported forever: its
    manifest and the records the manifest no longer vouches for are removed, and the
    collection resumes, redoing only the damaged blocks (same dataset, same hash)."""
    if not is_complete(out_dir):
        return None
    try:
        return Dataset.load(out_dir)
    except DataError as exc:
        log.warning("collect: the cached dataset is damaged (%s); collecting the damaged blocks again", exc)
    try:
        manifest = read_manifest(out_dir)
    except DataError:
        manifest = {"blocks": []}
    for b in manifest["blocks"]:
        path = block_path(out_dir, int(b["first"]))
        if path.exists() and "sha256" in b and hashlib.sha256(path.read_bytes()).hexdigest() != b["sha256"]:
            path.unlink()
    for name in (COMPLETE, MANIFEST):
        (out_dir / name).unlink(missing_ok=True)
    return None


def _actions_of(simulator_cfg: Mapping[str, Any]) -> tuple[str, ...]:
    from affexp import registry
    from affexp.types import ACTIONS

    name, _ = registry.params_of(simulator_cfg)
    return tuple(getattr(registry.load("simulator", name), "actions", ACTIONS))


def _pending(out_dir: Path, plan: Sequence[tuple[int, int]], rkey: str,
             fkey: str) -> tuple[list[tuple[int, int]], list[str], int]:
    """Blocks still to do, the names of damaged blocks found, and instances already done."""
    todo, damaged, done = [], [], 0
    for first, count in plan:
        if not block_path(out_dir, first).exists():
            todo.append((first, count))  # never finished (killed mid-block, or not started)
            continue
        try:
            record = check_block(out_dir, first, count, rkey, fkey)
        except DataError as exc:
            log.warning("re-collecting %s: %s", block_path(out_dir, first).stem, exc)
            damaged.append(block_path(out_dir, first).stem)
            block_path(out_dir, first).unlink(missing_ok=True)
            todo.append((first, count))
            continue
        done += sum(len(s["instances"]) + len(s["dropped"]) for s in record["settings"])
    return todo, damaged, done


def _plan(out_dir: Path, settings: int, chunk_size: int) -> tuple[list[tuple[int, int]], int]:
    """The blocks of the store under ``out_dir``: its own block size if it exists."""
    block = arrays.existing_block_settings(out_dir) or chunk_size
    if block != chunk_size:
        log.info("%s was started with blocks of %d settings; resuming with those (collect.chunk_size=%d "
                 "applies to new stores)", out_dir, block, chunk_size)
    return chunk_plan(settings, block), block


def _run(fn: Any, jobs: Sequence[Any], cfg: CollectConfig, total: int, initial: int, progress: bool,
         desc: str, land: Any = None) -> tuple[list[ChunkResult], float]:
    """Run the chunk jobs; with ``progress``, a bar on a terminal or a log line every 10 s.
    ``land`` writes what a Ray worker sends back (see :func:`run_jobs`)."""
    results: list[ChunkResult] = []
    start = time.perf_counter()
    bar = Progress(desc, total, "instances", initial=initial) if progress else contextlib.nullcontext()
    try:
        with bar:
            for res in run_jobs(fn, jobs, backend=cfg.backend, workers=cfg.workers, ray_address=cfg.ray_address,
                                land=land):
                results.append(res)
                if progress:
                    bar.update(sum(res.instances.values()) + sum(res.dropped.values()))
    except ClusterLost as exc:
        raise ClusterLost(f"{exc}; {len(results)} of the {len(jobs)} blocks to do were written and are kept: "
                           f"run the same job again to collect the other {len(jobs) - len(results)}") from None
    return results, time.perf_counter() - start


def _report(tracker: Tracker, dataset: Dataset, results: Sequence[ChunkResult], seconds: float,
            extra: Mapping[str, float]) -> dict[str, float | None]:
    m = dataset.manifest
    # The same names in every run: what a cached or fully resumed collection did not
    # measure is None (logged as NaN).
    metrics: dict[str, float | None] = {
        "instances": len(dataset), "settings": m["n_settings"], "dropped": m["dropped_total"],
        "resamples": m["resamples"], "features": m["n_features"], "resumed_chunks": None, "repaired_chunks": None,
        "workers": None, "finalize_seconds": None, **extra}
    for action in {**m["counts"], **m["dropped"]}:
        metrics[f"instances/{action}"] = m["counts"].get(action, 0)
        metrics[f"dropped/{action}"] = m["dropped"].get(action, 0)
    new = sum(sum(r.instances.values()) for r in results)
    measured = bool(results) and seconds > 0
    metrics["instances_per_s"] = new / seconds if measured else None
    metrics["seconds"] = seconds if measured else None
    t = Timings()
    for r in results:
        t.add(r.timings)
    for k, v in t.as_dict().items():
        metrics[f"worker_seconds/{k}"] = v if measured else None
    metrics["worker_cpu_seconds"] = sum(r.cpu_seconds for r in results) if measured else None
    tracker.log_metrics(metrics, prefix="collect/")
    tracker.log_artifact(dataset.root / MANIFEST, "collect")
    return metrics


def collect(settings: Mapping[str, Any], simulator_cfg: Mapping[str, Any], features_cfg: Mapping[str, Any],
            seed: int, out_dir: Path, *, tracker: Tracker, recorder: Recorder, progress: bool = True) -> Dataset:
    """Collect ``settings.settings`` settings into ``out_dir`` (resuming), or load them."""
    cfg = CollectConfig.from_config(settings)
    simulator_cfg, features_cfg = plain(simulator_cfg), plain(features_cfg)
    parts = collect_settings_hash_parts(settings, simulator_cfg, features_cfg, check_seed(seed))
    out_dir = Path(out_dir)
    with _locked(out_dir):
        dataset = _cached(out_dir)
        if dataset is not None:
            _report(tracker, dataset, [], 0.0, {"cached": 1})
            record_interactions(dataset, simulator_cfg, recorder, cfg.record_interactions)
            return dataset
        remove_partial_files(out_dir)
        rkey, fkey = raw_key(parts), feat_key(features_cfg)
        plan, block = _plan(out_dir, cfg.settings, cfg.chunk_size)
        todo, damaged, done = _pending(out_dir, plan, rkey, fkey)
        jobs = [ChunkJob(str(out_dir), f, c, cfg.settings, block, parts["seed"], simulator_cfg, features_cfg,
                         cfg.sampler, rkey, fkey) for f, c in todo]
        total = cfg.settings * (len(_actions_of(simulator_cfg)) + len(cfg.sequences))
        # Ray workers may be on machines without this directory: they send their blocks back.
        fn, land = (ship_chunk, land_chunk) if cfg.backend == "ray" else (run_chunk, None)
        results, seconds = _run(fn, jobs, cfg, total, done, progress, "collect", land)
        t = time.perf_counter()
        finalize(out_dir, plan, {"seed": parts["seed"], "config": parts})
        dataset = Dataset.load(out_dir)
        mark_complete(out_dir, {"hash": dataset.hash, "instances": len(dataset)})
        finalize_seconds = time.perf_counter() - t
    _report(tracker, dataset, results, seconds,
            {"cached": 0, "resumed_chunks": len(plan) - len(todo), "repaired_chunks": len(damaged),
             "workers": cfg.workers, "finalize_seconds": finalize_seconds})
    record_interactions(dataset, simulator_cfg, recorder, cfg.record_interactions)
    return dataset


def reextract_features(source: Dataset | Path, features_cfg: Mapping[str, Any], out_dir: Path, *,
                       workers: int = 1, backend: str = "joblib", tracker: Tracker | None = None,
                       progress: bool = True) -> Dataset:
    """Compute the features of ``features_cfg`` from ``source``'s stored raw data into
    ``out_dir``, without simulating. Raw blocks are hard-linked, not copied.

    With a deterministic extractor the result is identical (same hash) to collecting
    with ``features_cfg`` in the first place, so ``out_dir`` may be the ``stage_dir`` of
    ``collect_settings_hash_parts(..., features_cfg, ...)`` and later runs find it.
    """
    src = source if isinstance(source, Dataset) else Dataset.load(source)
    if not src.manifest.get("has_raw", True):
        raise DataError(f"dataset {src.root} holds no raw sensor data to re-extract features from")
    features_cfg = plain(features_cfg)
    out_dir = Path(out_dir)
    tracker = tracker or Tracker.disabled()
    config = dict(src.manifest.get("config", {}))
    if config:
        config["features"] = features_cfg
    cfg = CollectConfig(settings=src.manifest["n_settings"], chunk_size=1, workers=workers, backend=backend,
                        record_interactions=0, sampler={})
    with _locked(out_dir):
        if not is_complete(out_dir):
            remove_partial_files(out_dir)
            plan = [(int(b["first"]), int(b["count"])) for b in src.manifest["blocks"]]
            block = int(src.manifest["store"]["block_settings"])
            fkey = feat_key(features_cfg)
            todo, _, done = _pending(out_dir, plan, src.block_records[0]["raw_key"], fkey)
            jobs = [ReextractJob(str(src.root), str(out_dir), f, c, src.manifest["n_settings"], block, features_cfg,
                                 fkey) for f, c in todo]
            results, seconds = _run(run_reextract, jobs, cfg, len(src) + src.manifest["dropped_total"], done,
                                    progress, "re-extract")
            extra = {k: v for k, v in src.manifest.items() if k in ("seed",)}
            finalize(out_dir, plan, {**extra, "config": config, "derived_from": src.hash})
            dataset = Dataset.load(out_dir)
            mark_complete(out_dir, {"hash": dataset.hash, "instances": len(dataset)})
        else:
            dataset, results, seconds = Dataset.load(out_dir), [], 0.0
    _report(tracker, dataset, results, seconds, {"reextracted": 1})
    return dataset
