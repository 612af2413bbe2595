"""The unit of parallel work: collect (or re-extract) one chunk of settings and write it.

A job is a small, picklable description; the worker process builds its own simulator and
feature extractor from the config nodes through the registry (so plugins are imported in
the worker, never pickled), writes the chunk files itself and sends back only a summary.
That keeps inter-process traffic to a few kilobytes per chunk whatever the feature size;
with Ray on several machines, ``out_dir`` must be on storage they share.
"""

from __future__ import annotations

import os
import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from affexp.collection.interaction import Timings, build_setting, extract, interact
from affexp.collection.sampler import SamplerConfig, build_sampler
from affexp.data import chunks
from affexp.files import atomic_file
from affexp.data.hashing import combine
from affexp.data.records import FEATURE_DTYPE, as_features, effect_of


@dataclass(frozen=True)
class ChunkJob:
    """Collect settings ``first .. first+count`` into ``out_dir``."""

    out_dir: str
    first: int
    count: int
    seed: int
    simulator: Mapping[str, Any]
    features: Mapping[str, Any]
    sampler: Mapping[str, Any]
    raw_key: str
    feat_key: str
    physics_only: bool = False   # benchmark: act without scanning, extracting or storing


@dataclass(frozen=True)
class ReextractJob:
    """Re-extract the features of chunk ``first .. first+count`` of ``source`` into ``out_dir``."""

    source: str
    out_dir: str
    first: int
    count: int
    features: Mapping[str, Any]
    feat_key: str


@dataclass
class ChunkResult:
    first: int
    count: int
    instances: dict[str, int] = field(default_factory=dict)
    dropped: dict[str, int] = field(default_factory=dict)
    resamples: int = 0
    timings: Timings = field(default_factory=Timings)
    seconds: float = 0.0       # wall time in the worker
    cpu_seconds: float = 0.0   # CPU time of the worker process: unlike wall time, not inflated
                               # by other jobs competing for the cores
    pid: int = 0


def _build(group: str, cfg: Mapping[str, Any]) -> Any:
    from affexp import registry  # imported here: a worker process starts with nothing loaded

    return registry.build(group, dict(cfg))


def _fitted_extractor(cfg: Mapping[str, Any], first_obs: Any) -> Any:
    extractor = _build("features", cfg)
    extractor.fit([first_obs])
    return extractor


def run_chunk(job: ChunkJob) -> ChunkResult:
    """Simulate, perceive, extract and store one chunk (atomically: raw, then features)."""
    start, cpu = time.perf_counter(), time.process_time()
    result = ChunkResult(job.first, job.count, pid=os.getpid())
    sampler = build_sampler(job.sampler)
    sim = _build("simulator", job.simulator)
    try:
        if job.physics_only:
            _physics_only(sim, sampler, job, result)
            result.seconds, result.cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
            return result
        settings = [interact(sim, sampler, job.seed, i, sim.actions, result.timings)
                    for i in range(job.first, job.first + job.count)]
    finally:
        sim.close()
    t = time.perf_counter()
    extractor = _fitted_extractor(job.features, settings[0].before)
    result.timings.features += time.perf_counter() - t
    records = extract(extractor, settings, result.timings)
    t = time.perf_counter()
    out = Path(job.out_dir)
    raw_id = combine(chunks.write_raw(out, job.first, records, key=job.raw_key))
    layout = extractor.layout_
    effects = [i.effect for r in records for i in r.instances]
    chunks.write_feat(out, job.first, job.count, raw_id, layout.to_dict(), layout.fingerprint,
                      np.stack([r.entity for r in records]),
                      np.stack(effects) if effects else np.zeros((0, layout.n_features), FEATURE_DTYPE),
                      [len(r.instances) for r in records], key=job.feat_key)
    result.timings.storage += time.perf_counter() - t
    for r in records:
        result.resamples += r.resamples
        for inst in r.instances:
            result.instances[inst.action] = result.instances.get(inst.action, 0) + 1
        for d in r.dropped:
            result.dropped[d["action"]] = result.dropped.get(d["action"], 0) + 1
    result.seconds, result.cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    return result


def _physics_only(sim: Any, sampler: SamplerConfig, job: ChunkJob, result: ChunkResult) -> None:
    """The benchmark's floor: the same scenes and actions, nothing perceived or stored."""
    for i in range(job.first, job.first + job.count):
        build_setting(sim, sampler, job.seed, i, result.timings)
        t = time.perf_counter()
        state = sim.save_state()
        for action in sim.actions:
            sim.restore_state(state)
            gt = sim.act(action)
            key = "dropped" if gt.unstable else "instances"
            getattr(result, key)[action] = getattr(result, key).get(action, 0) + 1
        result.timings.physics += time.perf_counter() - t


def run_reextract(job: ReextractJob) -> ChunkResult:
    """Compute new features from a chunk's stored raw data; the raw file is hard-linked."""
    start, cpu = time.perf_counter(), time.process_time()
    result = ChunkResult(job.first, job.count, pid=os.getpid())
    src = chunks.RawChunk(chunks.raw_path(Path(job.source), job.first, job.count))
    dst = chunks.raw_path(Path(job.out_dir), job.first, job.count)
    t = time.perf_counter()
    _link_or_copy(src.path, dst)
    result.timings.storage += time.perf_counter() - t
    t = time.perf_counter()
    extractor = _fitted_extractor(job.features, src.before(0))
    befores = as_features(extractor.transform([src.before(s) for s in range(src.count)]))
    afters = as_features(extractor.transform([src.after(k) for k in range(src.n_instances)]))
    setting_of = np.repeat(np.arange(src.count), np.diff(src.offsets))
    effects = effect_of(befores[setting_of], afters) if len(afters) else np.zeros((0, befores.shape[1]), FEATURE_DTYPE)
    result.timings.features += time.perf_counter() - t
    t = time.perf_counter()
    layout = extractor.layout_
    chunks.write_feat(Path(job.out_dir), job.first, job.count, src.raw_id, layout.to_dict(), layout.fingerprint,
                      befores, effects, list(np.diff(src.offsets)), key=job.feat_key)
    result.timings.storage += time.perf_counter() - t
    for s in src.settings:
        for inst in s["instances"]:
            result.instances[inst["action"]] = result.instances.get(inst["action"], 0) + 1
        for d in s["dropped"]:
            result.dropped[d["action"]] = result.dropped.get(d["action"], 0) + 1
    result.seconds, result.cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    return result


def _link_or_copy(src: Path, dst: Path) -> None:
    """Hard-link ``src`` to ``dst`` (same content, no extra space), copying across devices."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    if dst.exists():
        dst.unlink()
    try:
        os.link(src, dst)
    except OSError:
        with open(src, "rb") as f, atomic_file(dst) as out:
            shutil.copyfileobj(f, out, length=1 << 22)
