"""A finished set of relation instances (entity, action, effect), read from disk.

``entities`` and ``effects`` are read-only memory maps of ``N x F`` float32 matrices, so
5 000 instances of 35 k features cost page cache, not process memory; row ``i`` of both,
``actions[i]``, ``setting[i]`` and ``outcomes[i]`` describe instance ``i``. Instances are
ordered by setting, then by action. ``raw(i)`` returns the stored sensor data before and
after instance ``i``, from which features can be re-extracted.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from affexp.data import chunks
from affexp.data.hashing import combine, dataset_hash, feature_digest
from affexp.data.records import FEATURE_DTYPE, InstanceRecord, SettingRecord
from affexp.data.store import EFFECTS, ENTITIES, chunk_plan, finalize, read_manifest
from affexp.errors import ConfigError, DataError
from affexp.features.layout import FeatureLayout
from affexp.types import Observation, Scene


def _load_matrix(path: Path, shape: tuple[int, int]) -> np.ndarray:
    try:
        arr = np.load(path, mmap_mode="r")
    except FileNotFoundError:
        raise DataError(f"{path} is missing; delete {path.parent} and re-run the collection") from None
    except ValueError as exc:  # numpy: "mmap length is greater than file size" and friends
        raise DataError(f"{path} is truncated or corrupt ({exc}); delete {path.parent} and re-run the collection") from None
    if arr.shape != shape or arr.dtype != FEATURE_DTYPE:
        raise DataError(f"{path} holds {arr.dtype}{list(arr.shape)}, the manifest says float32{list(shape)}; "
                        f"delete {path.parent} and re-run the collection")
    return arr


class Dataset:
    """Relation instances stored under ``root`` (see :meth:`load`)."""

    def __init__(self, root: Path, manifest: dict[str, Any], raw: list[chunks.RawChunk],
                 feat: list[chunks.FeatChunk]):
        self.root = Path(root)
        self.manifest = manifest
        self._raw = raw
        self._feat = feat
        self.layout = FeatureLayout.from_dict(manifest["layout"])
        self.actions = np.array([i["action"] for r in raw for s in r.settings for i in s["instances"]], dtype=str)
        self.setting = np.array([s["index"] for r in raw for s in r.settings for _ in s["instances"]], dtype=np.int64)
        self.outcomes: list[dict[str, Any]] = [i["outcome"] for r in raw for s in r.settings for i in s["instances"]]
        n, f = int(manifest["n_instances"]), int(manifest["n_features"])
        if len(self.actions) != n:
            raise DataError(f"{self.root / 'manifest.json'} counts {n} instances but the chunks hold "
                            f"{len(self.actions)}; delete {self.root} and re-run the collection")
        self.entities = _load_matrix(self.root / manifest["files"]["entities"], (n, f))
        self.effects = _load_matrix(self.root / manifest["files"]["effects"], (n, f))
        self._starts = np.array([r.first for r in raw])
        self._inst_starts = np.concatenate([[0], np.cumsum([r.n_instances for r in raw])]).astype(int)

    # ------------------------------------------------------------ opening
    @classmethod
    def load(cls, root: str | Path) -> "Dataset":
        """Open the dataset under ``root``; a missing, truncated or altered file is a
        :class:`DataError` naming it. Sizes are checked here; :meth:`verify` re-hashes."""
        root = Path(root)
        manifest = read_manifest(root)
        plan = [(int(c["first"]), int(c["count"])) for c in manifest["chunks"]]
        raw = [chunks.RawChunk(chunks.raw_path(root, f, c)) for f, c in plan]
        feat = [chunks.FeatChunk(chunks.feat_path(root, f, c)) for f, c in plan]
        return cls(root, manifest, raw, feat)

    @classmethod
    def from_arrays(cls, root: str | Path, layout: FeatureLayout, entities: np.ndarray, effects: np.ndarray,
                    actions: Sequence[str], setting: Sequence[int] | None = None,
                    scenes: Sequence[Scene] | None = None, outcomes: Sequence[dict[str, Any]] | None = None,
                    seed: int = 0) -> "Dataset":
        """Write a dataset from plain arrays (for testing later stages) and open it.

        ``setting`` defaults to one setting per instance; instances of one setting must
        share their entity. Such a dataset has no raw sensor data (``raw`` refuses).
        """
        entities = np.asarray(entities, dtype=FEATURE_DTYPE)
        effects = np.asarray(effects, dtype=FEATURE_DTYPE)
        n = len(actions)
        if entities.shape != (n, layout.n_features) or effects.shape != entities.shape:
            raise ConfigError(f"entities and effects must both be {n} x {layout.n_features} for {n} actions and "
                              f"{layout!r}, got {entities.shape} and {effects.shape}")
        setting = np.arange(n) if setting is None else np.asarray(setting, dtype=np.int64)
        if n == 0 or np.any(np.diff(setting) < 0) or setting[0] != 0 or np.any(np.diff(setting) > 1):
            raise ConfigError("setting must be non-decreasing consecutive indices from 0, one per instance")
        n_settings = int(setting[-1]) + 1
        scenes = list(scenes) if scenes is not None else [Scene()] * n_settings
        outcomes = list(outcomes) if outcomes is not None else [{} for _ in range(n)]
        if len(scenes) != n_settings or len(outcomes) != n:
            raise ConfigError(f"need {n_settings} scenes and {n} outcomes, got {len(scenes)} and {len(outcomes)}")
        empty = Observation(ranges=np.zeros((0, 0), np.float32), elevation=np.zeros(0), azimuth=np.zeros(0),
                            max_range=0.0, translation=0.0, rotation=0.0, tension=0.0)
        records = []
        for s in range(n_settings):
            rows = np.flatnonzero(setting == s)
            if not np.all(entities[rows] == entities[rows[0]]):
                raise ConfigError(f"instances of setting {s} have different entities; give them separate settings")
            records.append(SettingRecord(
                index=s, sim_seed=seed, scene=scenes[s], resamples=0, before=empty, entity=entities[rows[0]],
                instances=tuple(InstanceRecord(str(actions[i]), effects[i], empty, outcomes[i]) for i in rows)))
        return write_dataset(root, records, layout, extra={"seed": seed, "source": "from_arrays"})

    # ---------------------------------------------------------------- views
    @property
    def hash(self) -> str:
        return str(self.manifest["hash"])

    def __len__(self) -> int:
        return len(self.actions)

    @cached_property
    def scenes(self) -> list[Scene]:
        """One scene per setting (indexed by ``setting``)."""
        return [r.scene(s) for r in self._raw for s in range(r.count)]

    def indices(self, action: str) -> np.ndarray:
        """Rows of the instances of ``action``."""
        if action not in self.manifest["counts"]:
            raise ConfigError(f"no instances of action {action!r}; the dataset has {sorted(self.manifest['counts'])}")
        return np.flatnonzero(self.actions == action)

    def raw(self, i: int) -> tuple[Observation, Observation]:
        """The stored observations before and after instance ``i``."""
        if not self.manifest.get("has_raw", True):
            raise DataError(f"dataset {self.root} was built from arrays and holds no raw sensor data")
        if not 0 <= i < len(self):
            raise IndexError(f"instance {i} out of range for a dataset of {len(self)}")
        c = int(np.searchsorted(self._inst_starts, i, side="right")) - 1
        raw, k = self._raw[c], i - int(self._inst_starts[c])
        s = int(np.searchsorted(raw.offsets, k, side="right")) - 1
        return raw.before(s), raw.after(k)

    def chunks(self) -> list[tuple[chunks.RawChunk, chunks.FeatChunk]]:
        """The open chunk files, in setting order (for re-extraction and verification)."""
        return list(zip(self._raw, self._feat))

    # ------------------------------------------------------------ checking
    def verify(self) -> None:
        """Re-hash every stored array and recompute the content hash; raises
        :class:`DataError` naming the first file that does not match."""
        raw_d, feat_d = [], []
        for (raw, feat), start in zip(self.chunks(), self._inst_starts):
            raw.c.verify()
            feat.c.verify()
            got = raw.recompute_digests()
            if got != raw.raw_digests:
                raise DataError(f"{raw.path} does not match its recorded digests; delete it to re-create it")
            for s in range(raw.count):
                a, b = raw.offsets[s], raw.offsets[s + 1]
                feat_d.append(feature_digest(feat.layout_fingerprint, feat.entities[s], feat.effects[a:b]))
                rows = slice(start + a, start + b)
                if not (np.array_equal(self.effects[rows], feat.effects[a:b])
                        and np.all(self.entities[rows] == feat.entities[s])):
                    raise DataError(f"{self.root / ENTITIES} or {self.root / EFFECTS} differs from {feat.path.name}; "
                                    f"delete {self.root / 'COMPLETE'} and re-run the collection")
            raw_d.extend(got)
        if dataset_hash(self.layout.fingerprint, raw_d, feat_d) != self.hash:
            raise DataError(f"{self.root / 'manifest.json'} hash does not match the data; re-run the collection")

    def __repr__(self) -> str:
        counts = ", ".join(f"{a}: {n}" for a, n in self.manifest["counts"].items())
        return f"Dataset({self.root}, {len(self)} instances [{counts}], {self.layout.n_features} features)"


def write_dataset(root: str | Path, records: Sequence[SettingRecord], layout: FeatureLayout,
                  extra: dict[str, Any] | None = None, chunk_size: int = 64) -> Dataset:
    """Write setting records as a complete dataset under ``root`` and open it."""
    root = Path(root)
    plan = chunk_plan(len(records), chunk_size)
    for first, count in plan:
        part = records[first:first + count]
        raw_id = combine(chunks.write_raw(root, first, part, key="records"))
        effects = [i.effect for r in part for i in r.instances]
        chunks.write_feat(root, first, count, raw_id, layout.to_dict(), layout.fingerprint, np.stack([r.entity for r in part]),
                          np.stack(effects) if effects else np.zeros((0, layout.n_features), FEATURE_DTYPE),
                          [len(r.instances) for r in part], key="records")
    finalize(root, plan, extra or {})
    return Dataset.load(root)
