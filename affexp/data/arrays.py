"""How a dataset's arrays lie on disk: one zarr v3 group, chunked and zstd-compressed.

``<dataset>/store.zarr`` holds every number of the dataset exactly once::

    entities         float32  settings x F             one entity per setting (its actions share it)
    effects          float32  actions x settings x F   slot (a, s): action a of setting s
    before_ranges    uint16   settings x H x W         range images in mm (see records.py)
    after_ranges     uint16   actions x settings x H x W
    before_readings  float64  settings x 3             translation, rotation, tension
    after_readings   float64  actions x settings x 3
    elevation, azimuth float64 (H,), (W,)               the scanner's rays

An instance is a slot ``(action, setting)``; a dropped (unstable) action leaves its slot
empty, which costs nothing on disk (zarr does not store all-zero chunks). Putting the
action first makes one action's rows contiguous, so learning an action decompresses
only that action's effects.

Every array's setting axis is cut into *blocks* of ``block_settings`` consecutive
settings, the unit of writing and resuming: block ``b`` of every array is one file
(a zarr shard), written by one worker, so workers write in parallel without sharing a
file. Inside a shard, features are chunked by ``COLUMN_BLOCK`` columns, so a read of some
columns decompresses only the column blocks that hold them; scans are chunked per action
and block (25 images, 1.6 MB before compression: fewer, larger chunks write faster and
reading one image back for a replay still takes milliseconds). Chunks are blosc/zstd
compressed (byte shuffle for float32 features, 89-95 % exact zeros; bit shuffle for mm
ranges) and carry a CRC-32C that zarr checks on every read.

Why zarr: a kept library whose arrays are chunked, compressed and partially readable,
whose shards are separate files that processes write in parallel without locks, and which
other tools (xarray, dask, napari) open as they are. HDF5 needs a single writer (or MPI)
for one file; one ``.npz`` per block could be neither read column-block-wise nor
memory-mapped.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import DataError
from affexp.files import file_lock

STORE = "store.zarr"
#: Feature columns per chunk: 25 settings x 4 096 float32 = 400 KB before compression.
COLUMN_BLOCK = 4096
FEATURES = ("entities", "effects")
RAW = ("before_ranges", "after_ranges", "before_readings", "after_readings")
RAYS = ("elevation", "azimuth")
#: Arrays whose first axis is the action slot (the others start with the setting axis).
PER_ACTION = ("effects", "after_ranges", "after_readings")


def _zarr() -> Any:
    import zarr

    return zarr


def _codecs(kind: str) -> list[Any]:
    from zarr.codecs import BloscCodec, Crc32cCodec

    shuffle = "bitshuffle" if kind == "ranges" else "shuffle"
    return [BloscCodec(cname="zstd", clevel=3, shuffle=shuffle), Crc32cCodec()]


@dataclass(frozen=True)
class StoreSpec:
    """What the arrays' shapes are made of; the first writer creates them from it."""

    n_settings: int
    block_settings: int
    actions: tuple[str, ...]
    n_features: int
    scan_shape: tuple[int, int]      # (0, 0): no raw sensor data (a dataset built from arrays)
    range_dtype: str
    attrs: Mapping[str, Any]         # format, keys, layout, geometry: checked on every open

    @property
    def has_raw(self) -> bool:
        return min(self.scan_shape) > 0

    def shapes(self) -> dict[str, tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...], str, str]]:
        """Per array: (shape, shard shape, chunk shape, dtype, codec kind)."""
        s, b, a, f = self.n_settings, self.block_settings, len(self.actions), self.n_features
        cb = min(COLUMN_BLOCK, max(f, 1))
        fs = -(-max(f, 1) // cb) * cb  # a shard spans all columns (edge chunks are padded)
        out = {"entities": ((s, f), (b, fs), (b, cb), "float32", "features"),
               "effects": ((a, s, f), (a, b, fs), (1, b, cb), "float32", "features")}
        if self.has_raw:
            h, w = self.scan_shape
            out.update({"before_ranges": ((s, h, w), (b, h, w), (b, h, w), self.range_dtype, "ranges"),
                        "after_ranges": ((a, s, h, w), (a, b, h, w), (1, b, h, w), self.range_dtype, "ranges"),
                        "before_readings": ((s, 3), (b, 3), (b, 3), "float64", "features"),
                        "after_readings": ((a, s, 3), (a, b, 3), (a, b, 3), "float64", "features")})
        return out


def store_path(root: Path) -> Path:
    return Path(root) / STORE


@contextlib.contextmanager
def _creation_lock(root: Path) -> Iterator[None]:
    """Workers race to create the arrays; the first one does, the others open them."""
    with file_lock(Path(root) / ".store.lock"):
        yield


def ensure(root: Path, spec: StoreSpec, rays: tuple[np.ndarray, np.ndarray] | None) -> Any:
    """The zarr group under ``root``, created from ``spec`` (with ``rays`` written) if it does
    not exist yet; an existing group made from another spec is a :class:`DataError`."""
    root = Path(root)
    with _creation_lock(root):
        path = store_path(root)
        if (path / "zarr.json").exists():
            group = open_group(root, mode="r+")
            check_spec(group, spec, root)
            return group
        zarr = _zarr()
        group = zarr.open_group(str(path), mode="w")
        for name, (shape, shards, chunks, dtype, kind) in spec.shapes().items():
            group.create_array(name, shape=shape, shards=shards, chunks=chunks, dtype=dtype, fill_value=0,
                               compressors=_codecs(kind))
        if spec.has_raw and rays is not None:
            for name, values in zip(RAYS, rays):
                group.create_array(name, data=np.asarray(values, dtype=np.float64), compressors=None)
        group.attrs.update(_spec_attrs(spec))
        return group


def _spec_attrs(spec: StoreSpec) -> dict[str, Any]:
    return {**dict(spec.attrs), "n_settings": spec.n_settings, "block_settings": spec.block_settings,
            "actions": list(spec.actions), "n_features": spec.n_features, "scan_shape": list(spec.scan_shape),
            "range_dtype": spec.range_dtype}


def check_spec(group: Any, spec: StoreSpec, root: Path) -> None:
    want = _spec_attrs(spec)
    have = dict(group.attrs)
    diff = sorted(k for k in want if k not in ("block_settings", "layout") and have.get(k) != want[k])
    if diff:
        raise DataError(f"{store_path(root)} was written with a different {', '.join(diff)}; "
                        f"delete {root} to collect it again")


def open_group(root: Path, mode: str = "r") -> Any:
    path = store_path(root)
    if not (path / "zarr.json").exists():
        raise DataError(f"{path} is missing; delete {root} and re-run the collection")
    try:
        return _zarr().open_group(str(path), mode=mode)
    except Exception as exc:  # zarr raises assorted errors for damaged metadata
        raise DataError(f"{path} cannot be opened ({exc}); delete {root} and re-run the collection") from None


def existing_block_settings(root: Path) -> int | None:
    """The block size of the store under ``root`` if one exists (resuming keeps it)."""
    path = store_path(root) / "zarr.json"
    if not path.exists():
        return None
    return int(open_group(root).attrs["block_settings"])


def shard_key(name: str, block: int) -> str:
    """The file (relative to the store) that holds block ``block`` of array ``name``."""
    ndim = {"entities": 2, "effects": 3, "before_ranges": 3, "after_ranges": 4,
            "before_readings": 2, "after_readings": 3}[name]
    coords = [0] * ndim
    coords[1 if name in PER_ACTION else 0] = block
    return f"{name}/c/" + "/".join(str(c) for c in coords)


def setting_region(name: str, first: int, count: int) -> tuple[slice, ...]:
    rows = slice(first, first + count)
    return (slice(None), rows) if name in PER_ACTION else (rows,)


def read_rays(root: Path) -> tuple[np.ndarray, np.ndarray]:
    group = open_group(root)
    return np.asarray(group["elevation"][:]), np.asarray(group["azimuth"][:])


def link_raw(source: Path, dest: Path, block: int) -> None:
    """Hard-link block ``block`` of the raw arrays of ``source`` into ``dest`` (same bytes,
    no extra space; copied where a link is impossible). Both stores must share the block size."""
    import shutil

    for name in RAW:
        src = store_path(source) / shard_key(name, block)
        dst = store_path(dest) / shard_key(name, block)
        if not src.exists():
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.unlink(missing_ok=True)
        try:
            os.link(src, dst)
        except OSError:
            tmp = dst.with_name(f".{dst.name}.partial")
            shutil.copyfile(src, tmp)
            os.replace(tmp, dst)
