"""One block of a dataset: consecutive settings, written into the store by one worker.

A block is the unit of parallel writing and of resuming. :class:`BlockData` is what a
block holds, as plain numpy arrays in the store's slot layout (see :mod:`.arrays`), built
from setting records; :func:`write_block` puts it into the zarr arrays and then writes
``blocks/block-<first>.json``, the record that says the block is complete: its settings'
metadata (scenes, seeds, outcomes, dropped actions), their content digests and the size
and CRC-32 of every file the block wrote. The record is written last and atomically, so a
worker killed mid-block leaves no record and the block is simply written again.

:class:`BlockData` can be built wherever the records are (a worker, or a driver that
receives them from remote workers) and written by whoever has the store's directory.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from affexp.data import arrays
from affexp.data.hashing import FORMAT, combine, feature_digest, plain, raw_digest
from affexp.data.records import FEATURE_DTYPE, SettingRecord, range_code_dtype, range_codes
from affexp.errors import ConfigError, DataError
from affexp.stages.cache import atomic_write_text

BLOCK_DIR = "blocks"


def block_path(root: Path, first: int) -> Path:
    return Path(root) / BLOCK_DIR / f"block-{first:07d}.json"


def _readings(obs: Any) -> list[float]:
    return [obs.translation, obs.rotation, obs.tension]


def _geometry(obs: Any) -> dict[str, Any]:
    return plain({"max_range": obs.max_range, "scanner_origin": list(obs.scanner_origin)})


def _setting_meta(rec: SettingRecord) -> dict[str, Any]:
    return plain({
        "index": rec.index, "sim_seed": rec.sim_seed, "scene": rec.scene.to_dict(), "resamples": rec.resamples,
        "dropped": list(rec.dropped),
        "instances": [{"action": i.action, "outcome": i.outcome} for i in rec.instances],
    })


def instance_slots(meta: Mapping[str, Any], actions: Sequence[str]) -> list[int]:
    """The action slot of each instance of one setting (its action's index in ``actions``)."""
    index = {a: k for k, a in enumerate(actions)}
    try:
        slots = [index[i["action"]] for i in meta["instances"]]
    except KeyError as exc:
        raise ConfigError(f"setting {meta['index']} has an instance of {exc.args[0]!r}, which is not one of "
                          f"the dataset's actions {list(actions)}") from None
    if any(b <= a for a, b in zip(slots, slots[1:])):
        raise ConfigError(f"setting {meta['index']} has actions {[i['action'] for i in meta['instances']]}: a setting "
                          f"holds each action at most once, in the order {list(actions)}")
    return slots


@dataclass
class BlockData:
    """Settings ``first .. first+count`` in the store's layout, with their digests."""

    first: int
    settings: list[dict[str, Any]]
    entities: np.ndarray               # count x F
    effects: np.ndarray                # A x count x F (empty slots are zero)
    raw: dict[str, np.ndarray] | None  # before/after ranges (mm codes) and readings, or None
    geometry: dict[str, Any]
    rays: tuple[np.ndarray, np.ndarray] | None
    raw_digests: list[str]
    feat_digests: list[str]

    @property
    def count(self) -> int:
        return len(self.settings)

    @classmethod
    def from_records(cls, first: int, records: Sequence[SettingRecord], actions: Sequence[str],
                     layout_fingerprint: str) -> "BlockData":
        if not records:
            raise ConfigError("a block needs at least one setting")
        ref = records[0].before
        has_raw = ref.ranges.size > 0
        geometry = _geometry(ref)
        afters = [i.after for r in records for i in r.instances]
        for obs in [r.before for r in records] + afters:
            if (obs.ranges.shape != ref.ranges.shape or not np.array_equal(obs.elevation, ref.elevation)
                    or not np.array_equal(obs.azimuth, ref.azimuth) or _geometry(obs) != geometry):
                raise ConfigError("the simulator changed its scanner geometry between observations; "
                                  "every scan of a dataset must use the same rays")
        a, n, f = len(actions), len(records), len(records[0].entity)
        entities = np.stack([np.asarray(r.entity, dtype=FEATURE_DTYPE) for r in records])
        effects = np.zeros((a, n, f), dtype=FEATURE_DTYPE)
        metas = [_setting_meta(r) for r in records]
        raw = None
        if has_raw:
            dtype = range_code_dtype(float(ref.max_range))
            h, w = ref.ranges.shape
            raw = {"before_ranges": np.stack([range_codes(r.before.ranges, dtype) for r in records]),
                   "after_ranges": np.zeros((a, n, h, w), dtype=dtype),
                   "before_readings": np.array([_readings(r.before) for r in records], dtype=np.float64),
                   "after_readings": np.zeros((a, n, 3), dtype=np.float64)}
        raw_d, feat_d = [], []
        for s, (rec, meta) in enumerate(zip(records, metas)):
            if rec.index != first + s:
                raise ConfigError(f"block starting at setting {first} got setting {rec.index} at position {s}")
            slots = instance_slots(meta, actions)
            for slot, inst in zip(slots, rec.instances):
                effects[slot, s] = inst.effect
                if raw is not None:
                    raw["after_ranges"][slot, s] = range_codes(inst.after.ranges, raw["after_ranges"].dtype)
                    raw["after_readings"][slot, s] = _readings(inst.after)
            feat_d.append(feature_digest(layout_fingerprint, entities[s], effects[slots, s]))
            if raw is not None:
                raw_d.append(raw_digest(meta, geometry, (ref.elevation, ref.azimuth), raw["before_ranges"][s],
                                        raw["before_readings"][s], raw["after_ranges"][slots, s],
                                        raw["after_readings"][slots, s]))
            else:
                raw_d.append(raw_digest(meta, geometry, (), *(np.zeros(0),) * 4))
        rays = (np.asarray(ref.elevation, np.float64), np.asarray(ref.azimuth, np.float64)) if has_raw else None
        return cls(first, metas, entities, effects, raw, geometry, rays, raw_d, feat_d)

    @classmethod
    def features_only(cls, first: int, settings: Sequence[Mapping[str, Any]], raw_digests: Sequence[str],
                      entities: np.ndarray, effects: np.ndarray, actions: Sequence[str],
                      layout_fingerprint: str) -> "BlockData":
        """A block of new features for settings whose raw data is stored elsewhere
        (re-extraction); ``effects`` are in instance order, as :meth:`Dataset` rows."""
        entities = np.asarray(entities, dtype=FEATURE_DTYPE)
        slotted = np.zeros((len(actions), len(settings), entities.shape[1]), dtype=FEATURE_DTYPE)
        feat_d, k = [], 0
        for s, meta in enumerate(settings):
            slots = instance_slots(meta, actions)
            slotted[slots, s] = effects[k:k + len(slots)]
            k += len(slots)
            feat_d.append(feature_digest(layout_fingerprint, entities[s], slotted[slots, s]))
        return cls(first, [dict(m) for m in settings], entities, slotted, None, {}, None, list(raw_digests), feat_d)

    def spec(self, n_settings: int, block_settings: int, actions: Sequence[str],
             attrs: Mapping[str, Any]) -> arrays.StoreSpec:
        scan = tuple(self.raw["before_ranges"].shape[1:]) if self.raw else (0, 0)
        dtype = str(self.raw["before_ranges"].dtype) if self.raw else "uint16"
        return arrays.StoreSpec(n_settings=n_settings, block_settings=block_settings, actions=tuple(actions),
                                n_features=int(self.entities.shape[1]), scan_shape=scan,  # type: ignore[arg-type]
                                range_dtype=dtype, attrs={**attrs, "geometry": self.geometry})


def _file_facts(root: Path, keys: Sequence[str]) -> dict[str, dict[str, int]]:
    """Size and CRC-32 of the block's files. They are not fsynced: after a power cut a
    record may outlive its data, and a resumed collection finds that by these facts."""
    out = {}
    base = arrays.store_path(root)
    for key in keys:
        path = base / key
        if not path.exists():  # an all-zero block: zarr stores nothing, reads give zeros
            continue
        data = path.read_bytes()
        out[key] = {"bytes": len(data), "crc32": zlib.crc32(data)}
    return out


def block_spec(data: BlockData, *, n_settings: int, block_settings: int, actions: Sequence[str],
               layout: Mapping[str, Any], layout_fingerprint: str, raw_key: str, feat_key: str) -> arrays.StoreSpec:
    """The spec of the store ``data`` belongs in (checked against the store when written)."""
    if data.first % block_settings or (data.count != block_settings and data.first + data.count != n_settings):
        raise ConfigError(f"block at setting {data.first} with {data.count} settings does not match the store's "
                          f"blocks of {block_settings}")
    attrs = {"format": FORMAT, "raw_key": raw_key, "feat_key": feat_key, "layout_fingerprint": layout_fingerprint,
             "layout": dict(layout)}
    return data.spec(n_settings, block_settings, actions, attrs)


def write_block(root: Path, data: BlockData, *, n_settings: int, block_settings: int, actions: Sequence[str],
                layout: Mapping[str, Any], layout_fingerprint: str, raw_key: str, feat_key: str,
                raw_from: Path | None = None) -> dict[str, Any]:
    """Write ``data`` into the store under ``root`` (created by the first writer) and then
    its block record; returns the record. With ``raw_from``, the raw arrays are not in
    ``data`` but hard-linked from the same block of the dataset there (re-extraction)."""
    root = Path(root)
    spec = block_spec(data, n_settings=n_settings, block_settings=block_settings, actions=actions, layout=layout,
                      layout_fingerprint=layout_fingerprint, raw_key=raw_key, feat_key=feat_key)
    if raw_from is not None:
        spec = _with_source_raw(spec, raw_from)
    group = arrays.ensure(root, spec, data.rays if raw_from is None else arrays.read_rays(raw_from))
    b = data.first // block_settings
    names = list(arrays.FEATURES) + (list(arrays.RAW) if spec.has_raw else [])
    for name in names:  # left by an attempt that did not finish: zarr would merge into it
        (arrays.store_path(root) / arrays.shard_key(name, b)).unlink(missing_ok=True)
    if raw_from is not None:
        arrays.link_raw(raw_from, root, b)
    writes = {"entities": data.entities, "effects": data.effects, **(data.raw or {})}
    for name, values in writes.items():
        group[name][arrays.setting_region(name, data.first, data.count)] = values
    record = {"format": FORMAT, "first": data.first, "count": data.count, "raw_key": raw_key, "feat_key": feat_key,
              "layout_fingerprint": layout_fingerprint, "settings": data.settings, "raw_digests": data.raw_digests,
              "feat_digests": data.feat_digests, "raw_id": combine(data.raw_digests),
              "files": _file_facts(root, [arrays.shard_key(n, b) for n in names])}
    atomic_write_text(block_path(root, data.first), json.dumps(record, sort_keys=True, separators=(",", ":")))
    return record


def _with_source_raw(spec: arrays.StoreSpec, source: Path) -> arrays.StoreSpec:
    src = arrays.open_group(source)
    attrs = {**dict(spec.attrs), "geometry": src.attrs["geometry"]}
    return arrays.StoreSpec(spec.n_settings, spec.block_settings, tuple(src.attrs["actions"]), spec.n_features,
                            tuple(src.attrs["scan_shape"]), str(src.attrs["range_dtype"]), attrs)  # type: ignore[arg-type]


def read_block_record(root: Path, first: int) -> dict[str, Any]:
    path = block_path(root, first)
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"{path} is missing; delete {root / 'COMPLETE'} and re-run the collection") from None
    except ValueError:
        raise DataError(f"{path} is corrupt (not JSON); delete it and re-run the collection") from None
    if record.get("format") != FORMAT or record.get("first") != first:
        raise DataError(f"{path} is not a block record of this affexp ({FORMAT}); delete it and re-run the collection")
    return record


def check_files(root: Path, record: Mapping[str, Any], deep: bool) -> None:
    """Every file of the block is there with its recorded size (and CRC-32 if ``deep``)."""
    base = arrays.store_path(root)
    for key, facts in record["files"].items():
        path = base / key
        try:
            size = path.stat().st_size
        except FileNotFoundError:
            raise DataError(f"{path} is missing (block {record['first']}); re-run the collection to re-create it") from None
        if size != facts["bytes"]:
            state = "truncated" if size < facts["bytes"] else "longer than recorded"
            raise DataError(f"{path} is {state} ({size} of {facts['bytes']} bytes); re-run the collection to re-create it")
        if deep and zlib.crc32(path.read_bytes()) != facts["crc32"]:
            raise DataError(f"{path} is corrupt (fails its CRC-32); re-run the collection to re-create it")


def check_block(root: Path, first: int, count: int, raw_key: str, feat_key: str, deep: bool = True) -> dict[str, Any]:
    """The record of a complete, intact block, or :class:`DataError` naming what is wrong."""
    record = read_block_record(root, first)
    if record["count"] != count or record["raw_key"] != raw_key or record["feat_key"] != feat_key:
        raise DataError(f"{block_path(root, first)} was written by a different collection config; "
                        f"delete it to re-create the block")
    check_files(root, record, deep)
    return record
