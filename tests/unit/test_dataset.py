"""The dataset store: round trip, canonical hash, memory maps, and damage named by file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from affexp.data import Dataset, InstanceRecord, SettingRecord, effect_of, write_dataset
from affexp.data import container
from affexp.errors import ConfigError, DataError
from affexp.features.layout import Block, FeatureLayout
from affexp.types import Observation, Scene, SceneObject

LAYOUT = FeatureLayout([Block("scan.mean", "scanner", (2, 3), 8.0), Block("crane.tension", "crane", (), 20.0)])
ACTS = ("move-forward", "lift")


def observation(rng: np.random.Generator, tension: float = 0.0) -> Observation:
    return Observation(ranges=rng.random((4, 5)).astype(np.float32), elevation=np.linspace(1, -1, 4),
                       azimuth=np.linspace(1.5, -1.5, 5), max_range=8.0, translation=float(rng.random()),
                       rotation=float(rng.random()), tension=tension, scanner_origin=(0.2, 0.0, 0.4))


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
    assert isinstance(ds.entities, np.memmap) and isinstance(ds.effects, np.memmap)
    assert ds.entities.dtype == ds.effects.dtype == np.float32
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


def test_writing_over_an_old_dataset_leaves_only_the_new_chunks(tmp_path: Path) -> None:
    write_dataset(tmp_path / "d", records(10), LAYOUT, chunk_size=3)
    ds = write_dataset(tmp_path / "d", records(10), LAYOUT, chunk_size=5)
    assert len(list((tmp_path / "d" / "chunks").iterdir())) == 4
    ds.verify()


def test_a_truncated_chunk_is_named(tmp_path: Path) -> None:
    ds = write_dataset(tmp_path / "d", records(6), LAYOUT, chunk_size=3)
    chunk = sorted((ds.root / "chunks").glob("*.raw"))[1]
    data = chunk.read_bytes()
    chunk.write_bytes(data[: len(data) - 10])
    with pytest.raises(DataError, match=f"{chunk.name} is truncated"):
        Dataset.load(ds.root)


def test_a_flipped_byte_is_caught_by_verify(tmp_path: Path) -> None:
    ds = write_dataset(tmp_path / "d", records(6), LAYOUT, chunk_size=3)
    chunk = sorted((ds.root / "chunks").glob("*.feat"))[0]
    data = bytearray(chunk.read_bytes())
    data[container.Container(chunk).data_offset("effects") + 5] ^= 0xFF
    chunk.write_bytes(bytes(data))
    with pytest.raises(DataError, match=f"{chunk.name} is corrupt"):
        Dataset.load(ds.root).verify()


@pytest.mark.parametrize("name", ["entities.npy", "effects.npy"])
def test_a_truncated_matrix_is_named(tmp_path: Path, name: str) -> None:
    ds = write_dataset(tmp_path / "d", records(6), LAYOUT)
    path = ds.root / name
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(DataError, match=name):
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


def test_container_is_atomic_and_memory_mapped(tmp_path: Path) -> None:
    path = tmp_path / "x.bin"
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    container.write(path, {"a": a, "empty": np.zeros((0, 4))}, {"note": "hi"})
    c = container.verify(path)
    assert isinstance(c["a"], np.memmap) and np.array_equal(c["a"], a) and c["empty"].shape == (0, 4)
    assert c.meta == {"note": "hi"}
    with pytest.raises(RuntimeError):
        with container.atomic_file(tmp_path / "y.bin") as f:
            f.write(b"partial")
            raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == [path]  # no half-written file, no temporary left
