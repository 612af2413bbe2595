"""Finishing a dataset: the manifest over its blocks, and reading it back.

Blocks are the unit of writing and resuming (:mod:`.blocks`); once every block of the
plan is there, :func:`finalize` writes ``manifest.json`` - counts per action, dropped
instances, the layout, the content hash and the list of blocks - from the block records
alone (no array is read or copied: the store under ``store.zarr`` is the only copy of the
data). The manifest appears atomically and last, so a run killed during finalisation
simply finalises again.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from affexp.data import arrays
from affexp.data.blocks import BLOCK_DIR, block_path, read_block_record
from affexp.data.hashing import FORMAT, dataset_hash, plain
from affexp.errors import DataError
from affexp.files import atomic_write_text

MANIFEST = "manifest.json"


def chunk_plan(n_settings: int, chunk_size: int) -> list[tuple[int, int]]:
    """``(first, count)`` of every block: consecutive runs of ``chunk_size`` settings."""
    return [(f, min(chunk_size, n_settings - f)) for f in range(0, n_settings, chunk_size)]


def disk_bytes(root: Path) -> int:
    """Bytes the dataset under ``root`` takes on disk (files, counted once each)."""
    seen, total = set(), 0
    for p in Path(root).rglob("*"):
        if p.is_file():
            st = p.stat()
            if (st.st_dev, st.st_ino) not in seen:
                seen.add((st.st_dev, st.st_ino))
                total += st.st_size
    return total


def remove_partial_files(root: Path) -> None:
    """Half-written files of a killed run: ours (``.*.tmp``) and zarr's (``*.partial``)."""
    for pattern in (".*.tmp", "*.partial"):
        for p in Path(root).rglob(pattern):
            p.unlink(missing_ok=True)


def finalize(root: Path, plan: Sequence[tuple[int, int]], extra: Mapping[str, Any]) -> dict[str, Any]:
    """Write the manifest of the blocks of ``plan`` under ``root`` and return it.

    ``extra`` (seed, config, provenance) is stored in the manifest as it is. Block records
    that are not in ``plan`` (left over from an older store) are removed.
    """
    root = Path(root)
    if not plan:
        raise DataError(f"no blocks to finalise under {root}; a dataset needs at least one setting")
    records = [read_block_record(root, first) for first, _ in plan]
    group = arrays.open_group(root)
    attrs = dict(group.attrs)
    fingerprints = {r["layout_fingerprint"] for r in records}
    if fingerprints != {attrs["layout_fingerprint"]}:
        raise DataError(f"blocks under {root} were made with different feature layouts; "
                        f"the feature extractor must produce the same layout for every observation")
    raw_d = [d for r in records for d in r["raw_digests"]]
    feat_d = [d for r in records for d in r["feat_digests"]]
    counts: dict[str, int] = {}
    dropped: dict[str, int] = {}
    dropped_reasons: dict[str, int] = {}
    resamples = 0
    for r in records:
        for s in r["settings"]:
            resamples += int(s["resamples"])
            for inst in s["instances"]:
                counts[inst["action"]] = counts.get(inst["action"], 0) + 1
            for d in s["dropped"]:
                dropped[d["action"]] = dropped.get(d["action"], 0) + 1
                dropped_reasons[d["reason"]] = dropped_reasons.get(d["reason"], 0) + 1
    counts = {a: counts[a] for a in attrs["actions"] if a in counts}
    manifest = plain({
        "format": FORMAT,
        "hash": dataset_hash(attrs["layout_fingerprint"], raw_d, feat_d),
        "n_settings": len(raw_d),
        "n_instances": sum(counts.values()),
        "n_features": int(attrs["n_features"]),
        "counts": counts,
        "dropped": dropped,
        "dropped_total": sum(dropped.values()),
        "dropped_reasons": dropped_reasons,
        "resamples": resamples,
        "has_raw": min(attrs["scan_shape"]) > 0,
        "layout": attrs["layout"],
        "layout_fingerprint": attrs["layout_fingerprint"],
        "blocks": [{"first": r["first"], "count": r["count"], "sha256": _record_sha256(root, r["first"]),
                    "instances": sum(len(s["instances"]) for s in r["settings"])} for r in records],
        "store": {"path": arrays.STORE, "block_settings": int(attrs["block_settings"]), "actions": attrs["actions"],
                  "codec": "blosc zstd level 3 + crc32c, zarr v3 shards", "column_block": arrays.COLUMN_BLOCK},
        **extra,
    })
    _remove_strays(root, plan)
    remove_partial_files(root)
    manifest["disk_bytes"] = disk_bytes(root)
    manifest[SELF_HASH] = _manifest_digest(manifest)
    atomic_write_text(root / MANIFEST, json.dumps(manifest, sort_keys=True, indent=1))
    return manifest


#: The manifest's digest of its own content, so an edited manifest is caught on load
#: without re-hashing gigabytes of data (``Dataset.verify`` does that).
SELF_HASH = "manifest_sha256"


def _manifest_digest(manifest: Mapping[str, Any]) -> str:
    body = {k: v for k, v in manifest.items() if k != SELF_HASH}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _record_sha256(root: Path, first: int) -> str:
    """The block record's digest: the manifest vouches for each record (scenes, outcomes,
    file sizes and CRC-32s), so ``Dataset.load`` can tell an edited record."""
    return hashlib.sha256(block_path(root, first).read_bytes()).hexdigest()


def _remove_strays(root: Path, plan: Sequence[tuple[int, int]]) -> None:
    keep = {block_path(root, f).name for f, _ in plan}
    for p in (root / BLOCK_DIR).iterdir():
        if p.name not in keep and p.suffix == ".json":
            p.unlink()


def read_manifest(root: Path) -> dict[str, Any]:
    path = Path(root) / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"{path} is missing; {root} is not a finished dataset (re-run the collection)") from None
    except ValueError:
        raise DataError(f"{path} is corrupt (not JSON); delete {root} and re-run the collection") from None
    if manifest.get("format") != FORMAT:
        raise DataError(f"{path} has format {manifest.get('format')!r}, this affexp reads {FORMAT!r}; re-collect")
    if manifest.get(SELF_HASH) != _manifest_digest(manifest):
        raise DataError(f"{path} was altered (its digest does not match its content); delete {root} and re-collect")
    return manifest
