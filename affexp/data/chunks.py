"""One chunk of a dataset: a run of consecutive settings, stored as two container files.

``chunks/chunk-<first>-<count>.raw`` holds what the simulator produced (range images,
encoders, tension, scenes, seeds, ground-truth outcomes, dropped instances);
``.feat`` holds what a feature extractor made of it (one entity per setting, one effect
per instance). They are separate so that another extractor can re-use the raw files
(hard-linked) and write only new ``.feat`` files. A ``.feat`` names the raw file it was
computed from (``raw_id``), so a stale pair is never mistaken for a complete chunk.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from affexp.data import container
from affexp.data.hashing import combine, feature_digest, plain, raw_digest
from affexp.data.records import FEATURE_DTYPE, RANGE_DTYPE, SettingRecord
from affexp.errors import ConfigError, DataError
from affexp.types import Observation, Scene

CHUNK_DIR = "chunks"


def chunk_stem(first: int, count: int) -> str:
    return f"chunk-{first:07d}-{count:05d}"


def raw_path(root: Path, first: int, count: int) -> Path:
    return Path(root) / CHUNK_DIR / f"{chunk_stem(first, count)}.raw"


def feat_path(root: Path, first: int, count: int) -> Path:
    return Path(root) / CHUNK_DIR / f"{chunk_stem(first, count)}.feat"


def _readings(obs: Observation) -> list[float]:
    return [obs.translation, obs.rotation, obs.tension]


def _geometry(obs: Observation) -> dict[str, Any]:
    return {"max_range": obs.max_range, "scanner_origin": list(obs.scanner_origin)}


def _setting_meta(rec: SettingRecord) -> dict[str, Any]:
    return plain({
        "index": rec.index, "sim_seed": rec.sim_seed, "scene": rec.scene.to_dict(), "resamples": rec.resamples,
        "dropped": list(rec.dropped),
        "instances": [{"action": i.action, "outcome": i.outcome} for i in rec.instances],
    })


def write_raw(root: Path, first: int, records: Sequence[SettingRecord], key: str) -> tuple[str, ...]:
    """Write the ``.raw`` file of ``records`` (settings ``first ..``); returns raw digests."""
    if not records:
        raise ConfigError("a chunk needs at least one setting")
    ref = records[0].before
    elevation, azimuth, geometry = ref.elevation, ref.azimuth, plain(_geometry(ref))
    afters = [i.after for r in records for i in r.instances]
    for obs in [r.before for r in records] + afters:
        if (obs.ranges.shape != ref.ranges.shape or not np.array_equal(obs.elevation, elevation)
                or not np.array_equal(obs.azimuth, azimuth) or plain(_geometry(obs)) != geometry):
            raise ConfigError("the simulator changed its scanner geometry between observations; "
                              "every scan of a dataset must use the same rays")
    h, w = ref.ranges.shape
    before_ranges = np.stack([r.before.ranges for r in records]).astype(RANGE_DTYPE, copy=False)
    before_readings = np.array([_readings(r.before) for r in records], dtype=np.float64)
    after_ranges = (np.stack([o.ranges for o in afters]).astype(RANGE_DTYPE, copy=False) if afters
                    else np.zeros((0, h, w), dtype=RANGE_DTYPE))
    after_readings = np.array([_readings(o) for o in afters], dtype=np.float64).reshape(-1, 3)
    metas, digests, k = [], [], 0
    for s, rec in enumerate(records):
        if rec.index != first + s:
            raise ConfigError(f"chunk starting at setting {first} got setting {rec.index} at position {s}")
        meta = _setting_meta(rec)
        n = len(rec.instances)
        digests.append(raw_digest(meta, geometry, (elevation, azimuth), before_ranges[s], before_readings[s],
                                  after_ranges[k:k + n], after_readings[k:k + n]))
        metas.append(meta)
        k += n
    arrays = {"before_ranges": before_ranges, "before_readings": before_readings, "after_ranges": after_ranges,
              "after_readings": after_readings, "elevation": elevation, "azimuth": azimuth}
    meta_all = {"kind": "raw", "key": key, "first": first, "count": len(records), "geometry": geometry,
                "settings": metas, "raw_digests": digests, "raw_id": combine(digests)}
    container.write(raw_path(root, first, len(records)), arrays, meta_all)
    return tuple(digests)


def write_feat(root: Path, first: int, count: int, raw_id: str, layout_dict: dict[str, Any],
               layout_fingerprint: str, entities: np.ndarray, effects: np.ndarray,
               instances_per_setting: Sequence[int], key: str) -> tuple[str, ...]:
    """Write the ``.feat`` file: ``entities`` (``count x F``), ``effects`` (``n x F``)."""
    entities = np.asarray(entities, dtype=FEATURE_DTYPE)
    effects = np.asarray(effects, dtype=FEATURE_DTYPE).reshape(-1, entities.shape[1])
    digests, k = [], 0
    for s, n in enumerate(instances_per_setting):
        digests.append(feature_digest(layout_fingerprint, entities[s], effects[k:k + n]))
        k += n
    if k != len(effects) or len(instances_per_setting) != count:
        raise ConfigError(f"feature chunk at setting {first}: {len(effects)} effects for {k} instances")
    meta = {"kind": "feat", "key": key, "first": first, "count": count, "raw_id": raw_id,
            "layout": layout_dict, "layout_fingerprint": layout_fingerprint, "feat_digests": digests}
    container.write(feat_path(root, first, count), {"entities": entities, "effects": effects}, meta)
    return tuple(digests)


class RawChunk:
    """A ``.raw`` file opened for reading (arrays memory-mapped)."""

    def __init__(self, path: Path, verify: bool = False):
        self.c = container.verify(path) if verify else container.Container(path)
        self.path = Path(path)
        m = self.c.meta
        if m.get("kind") != "raw":
            raise DataError(f"{path} is not a raw chunk; delete it to re-create it")
        self.first, self.count = int(m["first"]), int(m["count"])
        self.settings: list[dict[str, Any]] = m["settings"]
        self.raw_digests: list[str] = m["raw_digests"]
        self.raw_id: str = m["raw_id"]
        self.key: str = m["key"]
        self.geometry: dict[str, Any] = m["geometry"]
        counts = [len(s["instances"]) for s in self.settings]
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(int)

    @property
    def n_instances(self) -> int:
        return int(self.offsets[-1])

    def _observation(self, ranges: str, readings: str, row: int) -> Observation:
        t, r, tension = (float(v) for v in self.c[readings][row])
        return Observation(ranges=self.c[ranges][row], elevation=np.asarray(self.c["elevation"]),
                           azimuth=np.asarray(self.c["azimuth"]), max_range=float(self.geometry["max_range"]),
                           translation=t, rotation=r, tension=tension,
                           scanner_origin=tuple(self.geometry["scanner_origin"]))

    def before(self, s: int) -> Observation:
        """The "before" observation of the chunk's ``s``-th setting."""
        return self._observation("before_ranges", "before_readings", s)

    def after(self, k: int) -> Observation:
        """The "after" observation of the chunk's ``k``-th instance."""
        return self._observation("after_ranges", "after_readings", k)

    def scene(self, s: int) -> Scene:
        return Scene.from_dict(self.settings[s]["scene"])

    def recompute_digests(self) -> list[str]:
        out = []
        for s, meta in enumerate(self.settings):
            a, b = self.offsets[s], self.offsets[s + 1]
            out.append(raw_digest(meta, self.geometry, (self.c["elevation"], self.c["azimuth"]),
                                  self.c["before_ranges"][s], self.c["before_readings"][s],
                                  self.c["after_ranges"][a:b], self.c["after_readings"][a:b]))
        return out


class FeatChunk:
    """A ``.feat`` file opened for reading (arrays memory-mapped)."""

    def __init__(self, path: Path, verify: bool = False):
        self.c = container.verify(path) if verify else container.Container(path)
        self.path = Path(path)
        m = self.c.meta
        if m.get("kind") != "feat":
            raise DataError(f"{path} is not a feature chunk; delete it to re-create it")
        self.first, self.count = int(m["first"]), int(m["count"])
        self.raw_id: str = m["raw_id"]
        self.key: str = m["key"]
        self.layout: dict[str, Any] = m["layout"]
        self.layout_fingerprint: str = m["layout_fingerprint"]
        self.feat_digests: list[str] = m["feat_digests"]

    @property
    def entities(self) -> np.ndarray:
        return self.c["entities"]

    @property
    def effects(self) -> np.ndarray:
        return self.c["effects"]


def check_raw(root: Path, first: int, count: int, key: str) -> RawChunk:
    """The verified ``.raw`` of settings ``first .. first+count``, or :class:`DataError`."""
    raw = RawChunk(raw_path(root, first, count), verify=True)
    if raw.key != key or raw.first != first or raw.count != count:
        raise DataError(f"{raw.path} was written by a different collection config; delete it to re-create it")
    return raw


def check_chunk(root: Path, first: int, count: int, raw_key: str, feat_key: str) -> tuple[RawChunk, FeatChunk]:
    """Both verified files of one chunk, or :class:`DataError` naming the bad one."""
    raw = check_raw(root, first, count, raw_key)
    feat = FeatChunk(feat_path(root, first, count), verify=True)
    if feat.key != feat_key or feat.raw_id != raw.raw_id or feat.count != count:
        raise DataError(f"{feat.path} does not belong to {raw.path.name}; delete it to re-create it")
    return raw, feat
