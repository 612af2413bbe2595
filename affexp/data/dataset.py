"""A finished set of relation instances (entity, action, effect), read from disk.

``entities`` and ``effects`` are ``N x F`` float32 :class:`~affexp.data.matrix.FeatureMatrix`
views of the zarr store: indexing one reads only the rows and columns asked for, so
50 000 instances of 35 k features cost what a stage reads, not 7 GB. Row ``i`` of both,
``actions[i]``, ``setting[i]`` and ``outcomes[i]`` describe instance ``i``; instances are
ordered by setting, then by action. :meth:`entity_columns` and :meth:`effect_columns` are
the block reads learning uses. ``raw(i)`` returns the stored sensor data before and after
instance ``i``, from which features can be re-extracted.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from affexp.data import arrays
from affexp.data.blocks import BLOCK_DIR, BlockData, block_path, check_files, instance_slots, read_block_record, write_block
from affexp.data.hashing import dataset_hash, feature_digest, raw_digest
from affexp.data.matrix import FeatureMatrix
from affexp.data.records import FEATURE_DTYPE, InstanceRecord, SettingRecord, ranges_from_codes
from affexp.data.store import MANIFEST, chunk_plan, finalize, read_manifest
from affexp.errors import ConfigError, DataError
from affexp.features.layout import FeatureLayout
from affexp.types import Observation, Scene


class Dataset:
    """Relation instances stored under ``root`` (see :meth:`load`)."""

    def __init__(self, root: Path, manifest: dict[str, Any], records: list[dict[str, Any]], group: Any):
        self.root = Path(root)
        self.manifest = manifest
        self._records = records
        self._group = group
        self.layout = FeatureLayout.from_dict(manifest["layout"])
        vocabulary = list(manifest["store"]["actions"])
        metas = [s for r in records for s in r["settings"]]
        self.actions = np.array([i["action"] for s in metas for i in s["instances"]], dtype=str)
        self.setting = np.array([s["index"] for s in metas for _ in s["instances"]], dtype=np.int64)
        self.slot = np.array([k for s in metas for k in instance_slots(s, vocabulary)], dtype=np.int64)
        self.outcomes: list[dict[str, Any]] = [i["outcome"] for s in metas for i in s["instances"]]
        self.sim_seeds = np.array([s["sim_seed"] for s in metas], dtype=np.int64)
        n, f = int(manifest["n_instances"]), int(manifest["n_features"])
        if len(self.actions) != n or len(metas) != manifest["n_settings"]:
            raise DataError(f"{self.root / MANIFEST} counts {n} instances but the block records hold "
                            f"{len(self.actions)}; delete {self.root} and re-run the collection")
        block = int(manifest["store"]["block_settings"])
        cb = int(manifest["store"]["column_block"])
        for name in arrays.FEATURES:
            if tuple(group[name].shape[-1:]) != (f,):
                raise DataError(f"{arrays.store_path(self.root) / name} has {group[name].shape[-1]} features, the "
                                f"manifest says {f}; delete {self.root} and re-run the collection")
        self.entities = FeatureMatrix(group["entities"], self.setting, None, "entities", block, cb)
        self.effects = FeatureMatrix(group["effects"], self.setting, self.slot, "effects", block, cb)

    # ------------------------------------------------------------ opening
    @classmethod
    def load(cls, root: str | Path) -> "Dataset":
        """Open the dataset under ``root``; a missing, truncated or altered file is a
        :class:`DataError` naming it. Every file is checked here against its recorded size
        and CRC-32, every block record against the manifest; :meth:`verify` re-hashes the data."""
        root = Path(root)
        manifest = read_manifest(root)
        records = []
        for b in manifest["blocks"]:
            first = int(b["first"])
            if "sha256" in b and _sha256(block_path(root, first)) not in (b["sha256"], None):
                raise DataError(f"{block_path(root, first)} was altered since the dataset was finished (its SHA-256 "
                                f"differs from the manifest's); re-run the collection to re-create it")
            records.append(read_block_record(root, first))
        for r in records:
            check_files(root, r, deep=True)  # every file's CRC-32: ~1 s a GB, so always
        raw_d = [d for r in records for d in r["raw_digests"]]
        feat_d = [d for r in records for d in r["feat_digests"]]
        if dataset_hash(manifest["layout_fingerprint"], raw_d, feat_d) != manifest["hash"]:
            raise DataError(f"the block records under {root / BLOCK_DIR} do not add up to the hash in "
                            f"{root / MANIFEST}; re-run the collection")
        return cls(root, manifest, records, arrays.open_group(root))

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
        return [Scene.from_dict(s["scene"]) for r in self._records for s in r["settings"]]

    def indices(self, action: str) -> np.ndarray:
        """Rows of the instances of ``action``."""
        if action not in self.manifest["counts"]:
            raise ConfigError(f"no instances of action {action!r}; the dataset has {sorted(self.manifest['counts'])}")
        return np.flatnonzero(self.actions == action)

    def entity_columns(self, rows: Any, cols: Any = None) -> np.ndarray:
        """Entities of instances ``rows`` (indices or a mask), features ``cols`` (default all):
        ``len(rows) x len(cols)`` float32, read block-wise (only those cells' chunks)."""
        return self.entities.block(rows, cols)

    def effect_columns(self, rows: Any, cols: Any = None) -> np.ndarray:
        """Effects of instances ``rows``, features ``cols``; as :meth:`entity_columns`."""
        return self.effects.block(rows, cols)

    def raw(self, i: int) -> tuple[Observation, Observation]:
        """The stored observations before and after instance ``i``."""
        if not self.manifest.get("has_raw", True):
            raise DataError(f"dataset {self.root} was built from arrays and holds no raw sensor data")
        if not 0 <= i < len(self):
            raise IndexError(f"instance {i} out of range for a dataset of {len(self)}")
        s, k = int(self.setting[i]), int(self.slot[i])
        g = self._group
        try:
            before = (g["before_ranges"][s], g["before_readings"][s])
            after = (g["after_ranges"][k, s], g["after_readings"][k, s])
        except Exception as exc:
            raise DataError(f"raw data of instance {i} in {arrays.store_path(self.root)} cannot be read ({exc}); "
                            f"delete {self.root} and re-run the collection") from None
        return self._observation(*before), self._observation(*after)

    @cached_property
    def _rays(self) -> tuple[np.ndarray, np.ndarray]:
        return arrays.read_rays(self.root)

    def _observation(self, codes: np.ndarray, readings: np.ndarray) -> Observation:
        geometry = self._group.attrs["geometry"]
        t, r, tension = (float(v) for v in readings)
        elevation, azimuth = self._rays
        return Observation(ranges=ranges_from_codes(codes), elevation=elevation, azimuth=azimuth,
                           max_range=float(geometry["max_range"]), translation=t, rotation=r, tension=tension,
                           scanner_origin=tuple(geometry["scanner_origin"]))

    @property
    def settings(self) -> list[dict[str, Any]]:
        """Per setting, its stored metadata (index, sim_seed, scene, resamples, dropped, instances)."""
        return [s for r in self._records for s in r["settings"]]

    @property
    def block_records(self) -> list[dict[str, Any]]:
        """The block records, in setting order (for re-extraction and verification)."""
        return list(self._records)

    # ------------------------------------------------------------ checking
    def verify(self) -> None:
        """Re-read every stored array, recompute every digest and the content hash; raises
        :class:`DataError` naming the first file or block that does not match."""
        g, vocabulary = self._group, list(self.manifest["store"]["actions"])
        fp = self.manifest["layout_fingerprint"]
        raw_d, feat_d = [], []
        for r in self._records:
            check_files(self.root, r, deep=True)
            first, count = int(r["first"]), int(r["count"])
            rows = slice(first, first + count)
            try:
                ent, eff = g["entities"][rows], g["effects"][:, rows]
                raw = ({n: g[n][arrays.setting_region(n, first, count)] for n in arrays.RAW}
                       if self.manifest["has_raw"] else None)
            except Exception as exc:
                raise DataError(f"block {first} of {arrays.store_path(self.root)} cannot be read ({exc}); "
                                f"delete {self.root} and re-run the collection") from None
            rays = self._rays if raw is not None else ()
            geometry = g.attrs["geometry"]
            for s, meta in enumerate(r["settings"]):
                slots = instance_slots(meta, vocabulary)
                feat_d.append(feature_digest(fp, ent[s], eff[slots, s]))
                if raw is not None:
                    raw_d.append(raw_digest(meta, geometry, rays, raw["before_ranges"][s], raw["before_readings"][s],
                                            raw["after_ranges"][slots, s], raw["after_readings"][slots, s]))
                else:
                    raw_d.append(raw_digest(meta, geometry, (), *(np.zeros(0),) * 4))
            if raw_d[-count:] != r["raw_digests"] or feat_d[-count:] != r["feat_digests"]:
                raise DataError(f"block {first} of {arrays.store_path(self.root)} does not match its recorded "
                                f"digests; delete {self.root} and re-run the collection")
        if dataset_hash(fp, raw_d, feat_d) != self.hash:
            raise DataError(f"{self.root / MANIFEST} hash does not match the data; re-run the collection")

    def __repr__(self) -> str:
        counts = ", ".join(f"{a}: {n}" for a, n in self.manifest["counts"].items())
        return f"Dataset({self.root}, {len(self)} instances [{counts}], {self.layout.n_features} features)"


def _sha256(path: Path) -> str | None:
    import hashlib

    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except FileNotFoundError:
        return None


def _vocabulary(records: Sequence[SettingRecord]) -> list[str]:
    """The thesis' actions in their usual order, then any others in order of appearance."""
    from affexp.types import ACTIONS

    seen: list[str] = []
    for r in records:
        for i in r.instances:
            if i.action not in seen:
                seen.append(i.action)
    return [a for a in ACTIONS if a in seen] + [a for a in seen if a not in ACTIONS]


def write_dataset(root: str | Path, records: Sequence[SettingRecord], layout: FeatureLayout,
                  extra: dict[str, Any] | None = None, chunk_size: int = 64) -> Dataset:
    """Write setting records as a complete dataset under ``root`` (replacing any dataset
    there) and open it. Every setting lists its instances in one fixed action order (the
    thesis' for its actions, else order of appearance), each action at most once."""
    root = Path(root)
    for old in (root / MANIFEST, root / "COMPLETE"):
        old.unlink(missing_ok=True)
    for old in (arrays.store_path(root), root / BLOCK_DIR):
        shutil.rmtree(old, ignore_errors=True)
    actions = _vocabulary(records) or ["none"]
    plan = chunk_plan(len(records), chunk_size)
    for first, count in plan:
        data = BlockData.from_records(first, records[first:first + count], actions, layout.fingerprint)
        write_block(root, data, n_settings=len(records), block_settings=chunk_size, actions=actions,
                    layout=layout.to_dict(), layout_fingerprint=layout.fingerprint, raw_key="records",
                    feat_key="records")
    finalize(root, plan, extra or {})
    return Dataset.load(root)
