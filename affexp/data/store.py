"""Finishing a dataset: one contiguous entity and effect matrix, and the manifest.

Chunks are the unit of writing and resuming; readers want one ``N x F`` matrix each for
entities and effects. :func:`finalize` streams the chunks into ``entities.npy`` and
``effects.npy`` (``.npy`` so that ``np.load(..., mmap_mode="r")`` maps them without
reading them), then writes ``manifest.json`` - counts per action, dropped instances, the
layout and the content hash. Every file appears atomically, and the manifest last, so a
run killed during finalisation simply finalises again.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from affexp.data.chunks import CHUNK_DIR, FeatChunk, RawChunk, feat_path, raw_path
from affexp.data.hashing import FORMAT, dataset_hash, plain
from affexp.data.records import FEATURE_DTYPE
from affexp.errors import DataError
from affexp.files import atomic_path, atomic_write_text

MANIFEST = "manifest.json"
ENTITIES = "entities.npy"
EFFECTS = "effects.npy"


def chunk_plan(n_settings: int, chunk_size: int) -> list[tuple[int, int]]:
    """``(first, count)`` of every chunk: consecutive runs of ``chunk_size`` settings."""
    return [(f, min(chunk_size, n_settings - f)) for f in range(0, n_settings, chunk_size)]


def _open_pairs(root: Path, plan: Sequence[tuple[int, int]]) -> list[tuple[RawChunk, FeatChunk]]:
    return [(RawChunk(raw_path(root, f, c)), FeatChunk(feat_path(root, f, c))) for f, c in plan]


def _write_matrix(path: Path, pairs: Sequence[tuple[RawChunk, FeatChunk]], which: str, n: int, f: int) -> None:
    """Stream one ``n x f`` matrix into ``path`` (atomically: a temporary file, then a rename)."""
    with atomic_path(path) as tmp:
        out = np.lib.format.open_memmap(tmp, mode="w+", dtype=FEATURE_DTYPE, shape=(n, f))
        row = 0
        for raw, feat in pairs:
            k = raw.n_instances
            if which == "effects":
                out[row:row + k] = feat.effects
            else:  # every instance of a setting shares the setting's entity
                out[row:row + k] = np.repeat(np.asarray(feat.entities), np.diff(raw.offsets), axis=0)
            row += k
        out.flush()
        del out


def finalize(root: Path, plan: Sequence[tuple[int, int]], extra: Mapping[str, Any]) -> dict[str, Any]:
    """Consolidate the chunks of ``plan`` under ``root`` and write the manifest.

    ``extra`` (seed, config, provenance) is stored in the manifest as it is. Returns the
    manifest. Chunk files that are not in ``plan`` (left over from another chunk size) are
    removed, so that the directory holds exactly one copy of every setting.
    """
    root = Path(root)
    if not plan:
        raise DataError(f"no chunks to finalise under {root}; a dataset needs at least one setting")
    pairs = _open_pairs(root, plan)
    fingerprints = {feat.layout_fingerprint for _, feat in pairs}
    if len(fingerprints) != 1:
        raise DataError(f"chunks under {root} were made with different feature layouts; "
                        f"the feature extractor must produce the same layout for every observation")
    layout = pairs[0][1].layout
    fingerprint = fingerprints.pop()
    n_features = int(pairs[0][1].entities.shape[1])
    raw_d = [d for raw, _ in pairs for d in raw.raw_digests]
    feat_d = [d for _, feat in pairs for d in feat.feat_digests]
    actions_order: list[str] = []
    counts: dict[str, int] = {}
    dropped: dict[str, int] = {}
    dropped_reasons: dict[str, int] = {}
    resamples = 0
    for raw, _ in pairs:
        for s in raw.settings:
            resamples += int(s["resamples"])
            for inst in s["instances"]:
                counts[inst["action"]] = counts.get(inst["action"], 0) + 1
                if inst["action"] not in actions_order:
                    actions_order.append(inst["action"])
            for d in s["dropped"]:
                dropped[d["action"]] = dropped.get(d["action"], 0) + 1
                dropped_reasons[d["reason"]] = dropped_reasons.get(d["reason"], 0) + 1
    n = sum(counts.values())
    _write_matrix(root / ENTITIES, pairs, "entities", n, n_features)
    _write_matrix(root / EFFECTS, pairs, "effects", n, n_features)
    manifest = plain({
        "format": FORMAT,
        "hash": dataset_hash(fingerprint, raw_d, feat_d),
        "n_settings": len(raw_d),
        "n_instances": n,
        "n_features": n_features,
        "counts": counts,
        "dropped": dropped,
        "dropped_total": sum(dropped.values()),
        "dropped_reasons": dropped_reasons,
        "resamples": resamples,
        "has_raw": bool(pairs[0][0].c["before_ranges"].size),
        "layout": layout,
        "layout_fingerprint": fingerprint,
        "chunks": [{"first": f, "count": c, "instances": raw.n_instances} for (f, c), (raw, _) in zip(plan, pairs)],
        "files": {"entities": ENTITIES, "effects": EFFECTS},
        **extra,
    })
    manifest[SELF_HASH] = _manifest_digest(manifest)
    _remove_strays(root, plan)
    atomic_write_text(root / MANIFEST, json.dumps(manifest, sort_keys=True, indent=1))
    return manifest


#: The manifest's digest of its own content, so an edited manifest is caught on load
#: without re-hashing gigabytes of data (``Dataset.verify`` does that).
SELF_HASH = "manifest_sha256"


def _manifest_digest(manifest: Mapping[str, Any]) -> str:
    import hashlib

    body = {k: v for k, v in manifest.items() if k != SELF_HASH}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _remove_strays(root: Path, plan: Sequence[tuple[int, int]]) -> None:
    keep = {raw_path(root, f, c).name for f, c in plan} | {feat_path(root, f, c).name for f, c in plan}
    for p in (root / CHUNK_DIR).iterdir():
        if p.name not in keep and p.suffix in (".raw", ".feat"):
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
