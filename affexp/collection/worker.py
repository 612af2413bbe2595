"""The unit of parallel work: collect (or re-extract) one chunk of settings and write it.

A job is a small, picklable description; the worker process builds its own simulator and
feature extractor from the config nodes through the registry (so plugins are imported in
the worker, never pickled), writes its block of the dataset's zarr store itself
(:func:`affexp.data.blocks.write_block`) and sends back only a summary. That keeps
inter-process traffic to a few kilobytes per chunk whatever the feature size. A worker on
another machine (the Ray backend) does not see ``out_dir``: :func:`ship_chunk` returns the
block encoded as its files, and the driver writes them (:func:`land_chunk`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from affexp.collection.interaction import Timings, build_setting, extract, interact, tried_actions
from affexp.collection.sampler import SamplerConfig, build_sampler
from affexp.data import arrays
from affexp.data.blocks import BlockData, instance_slots, read_block_record, write_block
from affexp.data.packed import PackedBlock, pack_block, unpack_block
from affexp.data.records import FEATURE_DTYPE, as_features, effect_of, ranges_from_codes
from affexp.simulators.behaviours import perform
from affexp.types import Observation


@dataclass(frozen=True)
class ChunkJob:
    """Collect settings ``first .. first+count`` (one block of ``block_settings`` of the
    ``n_settings``) into the store under ``out_dir``."""

    out_dir: str
    first: int
    count: int
    n_settings: int
    block_settings: int
    seed: int
    simulator: Mapping[str, Any]
    features: Mapping[str, Any]
    sampler: Mapping[str, Any]
    raw_key: str
    feat_key: str
    physics_only: bool = False   # benchmark: act without scanning, extracting or storing


@dataclass(frozen=True)
class ReextractJob:
    """Re-extract the features of block ``first .. first+count`` of ``source`` into ``out_dir``."""

    source: str
    out_dir: str
    first: int
    count: int
    n_settings: int
    block_settings: int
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
    """Simulate, perceive, extract and store one block (its record written last)."""
    return _run_chunk(job, pack=False)[0]


def ship_chunk(job: ChunkJob) -> tuple[ChunkResult, PackedBlock | None]:
    """:func:`run_chunk` for a worker that does not see the store (another machine of a Ray
    cluster): the block comes back encoded, for the driver to write (:func:`land_chunk`)."""
    return _run_chunk(job, pack=True)


def land_chunk(job: ChunkJob, shipped: tuple[ChunkResult, PackedBlock | None]) -> ChunkResult:
    """Write a shipped block into the store under ``job.out_dir`` (on the driver)."""
    result, packed = shipped
    if packed is not None:
        t = time.perf_counter()
        unpack_block(Path(job.out_dir), packed)
        result.timings.storage += time.perf_counter() - t
    return result


def _run_chunk(job: ChunkJob, pack: bool) -> tuple[ChunkResult, PackedBlock | None]:
    start, cpu = time.perf_counter(), time.process_time()
    result = ChunkResult(job.first, job.count, pid=os.getpid())
    sampler = build_sampler(job.sampler)
    sim = _build("simulator", job.simulator)
    try:
        if job.physics_only:
            _physics_only(sim, sampler, job, result)
            result.seconds, result.cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
            return result, None
        actions = tried_actions(sim, sampler)
        settings = [interact(sim, sampler, job.seed, i, actions, result.timings)
                    for i in range(job.first, job.first + job.count)]
    finally:
        sim.close()
    t = time.perf_counter()
    extractor = _fitted_extractor(job.features, settings[0].before)
    result.timings.features += time.perf_counter() - t
    records = extract(extractor, settings, result.timings)
    t = time.perf_counter()
    layout = extractor.layout_
    data = BlockData.from_records(job.first, records, actions, layout.fingerprint)
    where = {"n_settings": job.n_settings, "block_settings": job.block_settings, "actions": actions,
             "layout": layout.to_dict(), "layout_fingerprint": layout.fingerprint, "raw_key": job.raw_key,
             "feat_key": job.feat_key}
    packed = pack_block(data, **where) if pack else None
    if not pack:
        write_block(Path(job.out_dir), data, **where)
    result.timings.storage += time.perf_counter() - t
    for r in records:
        result.resamples += r.resamples
        for inst in r.instances:
            result.instances[inst.action] = result.instances.get(inst.action, 0) + 1
        for d in r.dropped:
            result.dropped[d["action"]] = result.dropped.get(d["action"], 0) + 1
    result.seconds, result.cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    return result, packed


def _physics_only(sim: Any, sampler: SamplerConfig, job: ChunkJob, result: ChunkResult) -> None:
    """The benchmark's floor: the same scenes and actions, nothing perceived or stored."""
    for i in range(job.first, job.first + job.count):
        build_setting(sim, sampler, job.seed, i, result.timings)
        t = time.perf_counter()
        state = sim.save_state()
        for action in tried_actions(sim, sampler):
            sim.restore_state(state)
            gt = perform(sim, action)
            key = "dropped" if gt.unstable else "instances"
            getattr(result, key)[action] = getattr(result, key).get(action, 0) + 1
        result.timings.physics += time.perf_counter() - t


def _stored_observations(source: Path, first: int, count: int) -> tuple[list[Any], list[Any], list[int]]:
    """The stored before (per setting) and after (per instance) observations of one block."""
    group = arrays.open_group(source)
    geometry = group.attrs["geometry"]
    elevation, azimuth = arrays.read_rays(source)
    rows = slice(first, first + count)
    before_r, before_x = group["before_ranges"][rows], group["before_readings"][rows]
    after_r, after_x = group["after_ranges"][:, rows], group["after_readings"][:, rows]
    record = read_block_record(source, first)

    def obs(codes: np.ndarray, readings: np.ndarray) -> Observation:
        return Observation(ranges=ranges_from_codes(codes), elevation=elevation, azimuth=azimuth,
                           max_range=float(geometry["max_range"]), translation=float(readings[0]),
                           rotation=float(readings[1]), tension=float(readings[2]),
                           scanner_origin=tuple(geometry["scanner_origin"]))

    actions = list(group.attrs["actions"])
    befores = [obs(before_r[s], before_x[s]) for s in range(count)]
    afters, per_setting = [], []
    for s, meta in enumerate(record["settings"]):
        slots = instance_slots(meta, actions)
        afters += [obs(after_r[k, s], after_x[k, s]) for k in slots]
        per_setting.append(len(slots))
    return befores, afters, per_setting


def run_reextract(job: ReextractJob) -> ChunkResult:
    """Compute new features from a block's stored raw data; the raw files are hard-linked."""
    start, cpu = time.perf_counter(), time.process_time()
    result = ChunkResult(job.first, job.count, pid=os.getpid())
    source = Path(job.source)
    record = read_block_record(source, job.first)
    befores, afters, per_setting = _stored_observations(source, job.first, job.count)
    t = time.perf_counter()
    extractor = _fitted_extractor(job.features, befores[0])
    entities = as_features(extractor.transform(befores))
    after_f = as_features(extractor.transform(afters)) if afters else np.zeros((0, entities.shape[1]), FEATURE_DTYPE)
    setting_of = np.repeat(np.arange(job.count), per_setting)
    effects = effect_of(entities[setting_of], after_f) if len(afters) else after_f
    result.timings.features += time.perf_counter() - t
    t = time.perf_counter()
    layout = extractor.layout_
    actions = tuple(arrays.open_group(source).attrs["actions"])
    data = BlockData.features_only(job.first, record["settings"], record["raw_digests"], entities, effects, actions,
                                   layout.fingerprint)
    write_block(Path(job.out_dir), data, n_settings=job.n_settings, block_settings=job.block_settings,
                actions=actions, layout=layout.to_dict(), layout_fingerprint=layout.fingerprint,
                raw_key=record["raw_key"], feat_key=job.feat_key, raw_from=source)
    result.timings.storage += time.perf_counter() - t
    for meta in record["settings"]:
        for inst in meta["instances"]:
            result.instances[inst["action"]] = result.instances.get(inst["action"], 0) + 1
        for d in meta["dropped"]:
            result.dropped[d["action"]] = result.dropped.get(d["action"], 0) + 1
    result.seconds, result.cpu_seconds = time.perf_counter() - start, time.process_time() - cpu
    return result
