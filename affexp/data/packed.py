"""A block encoded where it was collected and written where the store is.

A worker on another machine of a cluster does not see the dataset's directory. It writes
its block into a scratch store of the same spec (:func:`pack_block`: compression, CRC-32s
and the block record are all computed there, on the worker's CPU) and sends back the
bytes of the block's shard files with the record; the driver writes them into the real
store, the record last (:func:`unpack_block`). The files are byte for byte those
:func:`~affexp.data.blocks.write_block` would have written in place, so the dataset - and
its hash - is the same whichever side wrote it, and resuming works as for local workers.
What travels is the compressed block (~2.5 MB for 25 settings at 180 x 180 rays and
35 103 features, against ~31 MB of arrays), and the driver's work per block is writing it.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from affexp.data import arrays
from affexp.data.blocks import BlockData, block_path, block_spec, write_block
from affexp.stages.cache import atomic_write_text


@dataclass
class PackedBlock:
    """One block as files: what the driver writes into the store under its root."""

    first: int
    spec: arrays.StoreSpec
    rays: tuple[np.ndarray, np.ndarray] | None
    files: dict[str, bytes]     # shard key (relative to the store) -> bytes; all-zero shards are absent
    keys: list[str]             # every shard key of the block, so stale ones are removed
    record: dict[str, Any]

    @property
    def nbytes(self) -> int:
        return sum(len(b) for b in self.files.values())


def pack_block(data: BlockData, *, n_settings: int, block_settings: int, actions: Sequence[str],
               layout: Mapping[str, Any], layout_fingerprint: str, raw_key: str, feat_key: str) -> PackedBlock:
    """Encode ``data`` as the block files of a store with these parameters (see :func:`write_block`)."""
    kwargs = {"n_settings": n_settings, "block_settings": block_settings, "actions": actions, "layout": layout,
              "layout_fingerprint": layout_fingerprint, "raw_key": raw_key, "feat_key": feat_key}
    spec = block_spec(data, **kwargs)
    b = data.first // block_settings
    names = list(arrays.FEATURES) + (list(arrays.RAW) if spec.has_raw else [])
    keys = [arrays.shard_key(n, b) for n in names]
    with tempfile.TemporaryDirectory(prefix="affexp-block-") as scratch:
        record = write_block(Path(scratch), data, **kwargs)
        base = arrays.store_path(Path(scratch))
        files = {key: (base / key).read_bytes() for key in record["files"]}
    return PackedBlock(data.first, spec, data.rays, files, keys, record)


def unpack_block(root: Path, packed: PackedBlock) -> dict[str, Any]:
    """Write ``packed`` into the store under ``root`` (created if it is the first block),
    then its record; returns the record."""
    root = Path(root)
    arrays.ensure(root, packed.spec, packed.rays)
    base = arrays.store_path(root)
    for key in packed.keys:
        path = base / key
        if key not in packed.files:
            path.unlink(missing_ok=True)  # an all-zero block: zarr reads zeros where no file is
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        # Not atomic and not fsynced, like zarr's own writes: the record, written last and
        # atomically, carries each file's size and CRC-32, and a resumed run checks them.
        path.write_bytes(packed.files[key])
    atomic_write_text(block_path(root, packed.first), json.dumps(packed.record, sort_keys=True, separators=(",", ":")))
    return packed.record
