"""The dataset store: round trip, canonical hash, block-wise reads, and damage named by file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from affexp.data import Dataset, InstanceRecord, SettingRecord, effect_of, stored_observation, write_dataset
from affexp.data.matrix import FeatureMatrix, read_block
from affexp.errors import ConfigError, DataError
from affexp.features.layout import Block, FeatureLayout
from affexp.types import Observation, Scene, SceneObject

LAYOUT = FeatureLayout([Block("scan.mean", "scanner", (2, 3), 8.0), Block("crane.tension", "crane", (), 20.0)])
ACTS = ("move-forward", "lift")


def observation(rng: np.random.Generator, tension: float = 0.0) -> Observation:
    return stored_observation(Observation(ranges=8 * rng.random((4, 5)).astype(np.float32), elevation=np.linspace(1, -1, 4),
                       azimuth=np.linspace(1.5, -1.5, 5), max_range=8.0, translation=float(rng.random()),
                       rotation=float(rng.random()), tension=tension, scanner_origin=(0.2, 0.0, 0.4)))


def records(n_settings: int, seed: int = 0, drop_every: int = 0) -> list[SettingRecord]:
    rng = np.random.default_rng(seed)
    out = []
    for s in range(n_settings):
        entity = rng.random(LAYOUT.n_features).astype(np.float32)
        insts, dropped = [], []
        for k, a in enumerate(ACTS):
            if drop_every and (s * len(ACTS) + k) % drop_every == 0:
                dropped.append({"action": a, "reason": "object 0 left the world"})
                continue
            after = rng.random(LAYOUT.n_features).astype(np.float32)
            insts.append(InstanceRecord(a, effect_of(entity, after), observation(rng), {"held": None, "k": k}))
        out.append(SettingRecord(index=s, sim_seed=100 + s, scene=Scene((SceneObject("box", (0.1, 0.1, 0.1), (0.5, s * 0.01)),)),
                                 resamples=s % 2, before=observation(rng), entity=entity, instances=tuple(insts),
                                 dropped=tuple(dropped)))
    return out


def test_round_trip_keeps_every_instance(tmp_path: Path) -> None:
    recs = records(7, drop_every=4)
    ds = write_dataset(tmp_path / "d", recs, LAYOUT, chunk_size=3)
    flat = [(r, i) for r in recs for i in r.instances]
    assert len(ds) == len(flat) == 14 - 4
    assert ds.layout == LAYOUT
    assert isinstance(ds.entities, FeatureMatrix) and isinstance(ds.effects, FeatureMatrix)
    assert ds.entities.dtype == ds.effects.dtype == np.float32 and ds.effects.shape == (len(flat), LAYOUT.n_features)
    for row, (r, inst) in enumerate(flat):
        assert ds.actions[row] == inst.action and ds.setting[row] == r.index
        assert np.array_equal(ds.entities[row], r.entity) and np.array_equal(ds.effects[row], inst.effect)
        assert ds.outcomes[row] == inst.outcome
        before, after = ds.raw(row)
        assert np.array_equal(before.ranges, r.before.ranges) and np.array_equal(after.ranges, inst.after.ranges)
        assert (after.translation, after.rotation, after.tension) == (inst.after.translation, inst.after.rotation, 0.0)
        assert np.array_equal(after.elevation, inst.after.elevation) and after.scanner_origin == (0.2, 0.0, 0.4)
    assert [s.to_json() for s in ds.scenes] == [r.scene.to_json() for r in recs]
    ds.verify()


def test_manifest_counts_match_the_data(tmp_path: Path) -> None:
    ds = write_dataset(tmp_path / "d", records(9, drop_every=5), LAYOUT, chunk_size=4)
    m = ds.manifest
    for a in ACTS:
        assert m["counts"][a] == len(ds.indices(a)) == int((ds.actions == a).sum())
    assert m["n_instances"] == len(ds) == sum(m["counts"].values())
    assert m["dropped_total"] == sum(m["dropped"].values()) == 18 - len(ds)
    assert m["dropped_reasons"] == {"object 0 left the world": m["dropped_total"]}
    assert m["n_settings"] == len(ds.scenes) == 9 and m["resamples"] == 4
    assert json.loads((ds.root / "manifest.json").read_text()) == m
    with pytest.raises(ConfigError, match="no instances of action 'drop'"):
        ds.indices("drop")


def test_hash_is_canonical_whatever_the_chunking(tmp_path: Path) -> None:
    a = write_dataset(tmp_path / "a", records(10), LAYOUT, chunk_size=1)
    b = write_dataset(tmp_path / "b", records(10), LAYOUT, chunk_size=64)
    c = write_dataset(tmp_path / "c", records(10, seed=1), LAYOUT, chunk_size=64)
    assert a.hash == b.hash != c.hash
    changed = records(10)
    changed[4].instances[0].outcome["held"] = 0
    assert write_dataset(tmp_path / "e", changed, LAYOUT).hash != a.hash


def test_writing_over_an_old_dataset_leaves_only_the_new_blocks(tmp_path: Path) -> None:
    write_dataset(tmp_path / "d", records(10), LAYOUT, chunk_size=3)
    ds = write_dataset(tmp_path / "d", records(10), LAYOUT, chunk_size=5)
    assert len(list((tmp_path / "d" / "blocks").iterdir())) == 2
    assert ds.manifest["store"]["block_settings"] == 5
    ds.verify()


def test_the_data_is_stored_once(tmp_path: Path) -> None:
    """Entities once per setting, not per instance; no second copy of any matrix."""
    ds = write_dataset(tmp_path / "d", records(8), LAYOUT, chunk_size=4)
    files = [p.relative_to(ds.root).as_posix() for p in ds.root.rglob("*") if p.is_file()]
    assert not [f for f in files if f.endswith((".npy", ".raw", ".feat"))]
    assert ds.root.joinpath("store.zarr", "entities", "zarr.json").exists()
    import zarr

    group = zarr.open_group(str(ds.root / "store.zarr"), mode="r")
    assert group["entities"].shape == (8, LAYOUT.n_features)
    assert group["effects"].shape == (len(ACTS), 8, LAYOUT.n_features)
    stored = sum(p.stat().st_size for p in ds.root.rglob("*") if p.is_file() and p.name != "manifest.json")
    assert ds.manifest["disk_bytes"] == stored  # what the manifest says it took, itself excepted


def test_block_reads_equal_numpy_indexing(tmp_path: Path) -> None:
    recs = records(11, drop_every=3)
    ds = write_dataset(tmp_path / "d", recs, LAYOUT, chunk_size=4)
    ent = np.stack([r.entity for r in recs for _ in r.instances])
    eff = np.stack([i.effect for r in recs for i in r.instances])
    assert np.array_equal(np.asarray(ds.entities), ent) and np.array_equal(np.asarray(ds.effects), eff)
    rng = np.random.default_rng(0)
    for _ in range(20):
        rows = rng.integers(0, len(ds), rng.integers(1, 12))  # unsorted, with repeats
        cols = rng.integers(0, LAYOUT.n_features, rng.integers(1, 6))
        for matrix, dense in ((ds.entities, ent), (ds.effects, eff)):
            want = dense[np.ix_(rows, cols)]
            assert np.array_equal(read_block(matrix, rows, cols), want)
            assert np.array_equal(matrix[np.ix_(rows, cols)], want)
            assert np.array_equal(matrix[rows][:, cols], want)
            assert np.array_equal(read_block(dense, rows, cols), want)
    mask = ds.actions == "lift"
    assert np.array_equal(ds.effect_columns(mask, [0, 6]), eff[mask][:, [0, 6]])
    assert np.array_equal(ds.entity_columns(ds.indices("lift")), ent[mask])
    assert np.array_equal(ds.effects[3, 2:5], eff[3, 2:5]) and ds.effects[4, 1] == eff[4, 1]


def test_a_truncated_shard_is_named(tmp_path: Path) -> None:
    ds = write_dataset(tmp_path / "d", records(6), LAYOUT, chunk_size=3)
    shard = ds.root / "store.zarr" / "after_ranges" / "c" / "0" / "1" / "0" / "0"
    data = shard.read_bytes()
    shard.write_bytes(data[: len(data) - 10])
    with pytest.raises(DataError, match="after_ranges/c/0/1/0/0 is truncated"):
        Dataset.load(ds.root)


def test_a_flipped_byte_is_caught_on_read_and_by_verify(tmp_path: Path) -> None:
    ds = write_dataset(tmp_path / "d", records(6), LAYOUT, chunk_size=3)
    shard = ds.root / "store.zarr" / "effects" / "c" / "0" / "0" / "0"
    opened = Dataset.load(ds.root)
    data = bytearray(shard.read_bytes())
    data[len(data) // 3] ^= 0xFF
    shard.write_bytes(bytes(data))  # same size: only the checksums can tell
    with pytest.raises(DataError, match="effects/c/0/0/0 is corrupt"):
        Dataset.load(ds.root)  # the file's CRC-32, on every load
    with pytest.raises(DataError, match="effects/c/0/0/0 is corrupt"):
        opened.verify()
    with pytest.raises(DataError, match="effects in .* cannot be read"):
        np.asarray(opened.effects)  # altered after loading: zarr's chunk CRC-32C, on read


def test_an_edited_block_record_is_caught_on_load(tmp_path: Path) -> None:
    ds = write_dataset(tmp_path / "d", records(6), LAYOUT, chunk_size=3)
    record = ds.root / "blocks" / "block-0000003.json"
    record.write_text(record.read_text().replace('"sim_seed":', '"sim_seed": 1, "x":', 1))
    with pytest.raises(DataError, match="block-0000003.json was altered"):
        Dataset.load(ds.root)


def test_a_missing_block_record_is_named(tmp_path: Path) -> None:
    ds = write_dataset(tmp_path / "d", records(6), LAYOUT, chunk_size=3)
    (ds.root / "blocks" / "block-0000003.json").unlink()
    with pytest.raises(DataError, match="block-0000003.json is missing"):
        Dataset.load(ds.root)


def test_missing_or_corrupt_manifest_is_a_data_error(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="manifest.json is missing"):
        Dataset.load(tmp_path)
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(DataError, match="manifest.json is corrupt"):
        Dataset.load(tmp_path)


def test_from_arrays_builds_a_dataset_for_later_stages(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    n = 12
    setting = np.repeat(np.arange(6), 2)
    entities = rng.random((6, LAYOUT.n_features))[setting]
    effects = rng.normal(size=(n, LAYOUT.n_features))
    actions = list(ACTS) * 6
    ds = Dataset.from_arrays(tmp_path / "d", LAYOUT, entities, effects, actions, setting=setting)
    assert len(ds) == n and np.array_equal(ds.effects, effects.astype(np.float32))
    assert np.array_equal(ds.entities, entities.astype(np.float32)) and list(ds.actions) == actions
    assert list(ds.indices("lift")) == list(range(1, n, 2))
    assert Dataset.from_arrays(tmp_path / "e", LAYOUT, entities, effects, actions, setting=setting).hash == ds.hash
    with pytest.raises(DataError, match="no raw sensor data"):
        ds.raw(0)
    with pytest.raises(ConfigError, match="different entities"):
        Dataset.from_arrays(tmp_path / "f", LAYOUT, rng.random((n, LAYOUT.n_features)), effects, actions, setting=setting)


def test_settings_must_keep_one_action_order(tmp_path: Path) -> None:
    recs = records(3)
    recs[1] = SettingRecord(index=1, sim_seed=0, scene=Scene(), resamples=0, before=recs[1].before,
                            entity=recs[1].entity, instances=tuple(reversed(recs[1].instances)))
    with pytest.raises(ConfigError, match="each action at most once, in the order"):
        write_dataset(tmp_path / "d", recs, LAYOUT)
