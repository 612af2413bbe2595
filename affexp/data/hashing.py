"""Content digests: per setting, then per dataset, independent of how data was chunked.

A dataset's hash is a function of its settings' contents in setting order only, so the
number of workers, the chunk size and the history of interruptions cannot change it.
Each setting has a *raw* digest (scene, seeds, outcomes, the raw sensor data) and a
*feature* digest (entity and effect vectors with the layout's fingerprint); keeping them
apart lets features be re-extracted without touching the raw digests.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

#: Version of the on-disk format; part of every collection's cache key. 2: one zarr store
#: (blosc/zstd) instead of chunk files plus two .npy matrices, ranges in millimetres.
FORMAT = "affexp-dataset-2"


def _bytes(a: np.ndarray) -> np.ndarray:
    """The bytes of ``a`` as a flat uint8 view (a copy only if ``a`` is not contiguous)."""
    return np.ascontiguousarray(a).reshape(-1).view(np.uint8)


def _np_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot store {type(obj).__name__} in dataset metadata")


def canonical(obj: Any) -> str:
    """The one JSON spelling of ``obj`` (sorted keys, numpy scalars as Python numbers)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=_np_default, allow_nan=True)


def plain(obj: Any) -> Any:
    """``obj`` as it reads back from JSON, so in-memory and stored metadata hash alike."""
    return json.loads(canonical(obj))


def _update(h: "hashlib._Hash", a: np.ndarray) -> None:
    a = np.ascontiguousarray(a)
    h.update(f"{a.dtype.str}{a.shape}".encode())
    h.update(_bytes(a))


def raw_digest(meta: Mapping[str, Any], geometry: Mapping[str, Any], rays: Sequence[np.ndarray],
               before_ranges: np.ndarray, before_readings: np.ndarray, after_ranges: np.ndarray,
               after_readings: np.ndarray) -> str:
    """Digest of one setting's raw data; ``meta`` and ``geometry`` must be JSON-plain,
    ``rays`` is ``(elevation, azimuth)``, ranges are the stored millimetre codes."""
    h = hashlib.sha256(b"raw\0")
    h.update(canonical(meta).encode())
    h.update(canonical(geometry).encode())
    for a in (*rays, before_ranges, before_readings, after_ranges, after_readings):
        _update(h, a)
    return h.hexdigest()


def feature_digest(layout_fingerprint: str, entity: np.ndarray, effects: np.ndarray) -> str:
    """Digest of one setting's entity (``F``) and effects (``k x F``)."""
    h = hashlib.sha256(b"feat\0")
    h.update(layout_fingerprint.encode())
    _update(h, entity)
    _update(h, effects)
    return h.hexdigest()


def dataset_hash(layout_fingerprint: str, raw: Sequence[str], feat: Sequence[str]) -> str:
    """The content hash over every setting in order."""
    h = hashlib.sha256(FORMAT.encode())
    h.update(layout_fingerprint.encode())
    h.update(str(len(raw)).encode())
    for r, f in zip(raw, feat, strict=True):
        h.update(bytes.fromhex(r))
        h.update(bytes.fromhex(f))
    return h.hexdigest()


def combine(digests: Iterable[str]) -> str:
    """One digest standing for an ordered list of digests (a raw chunk's identity)."""
    h = hashlib.sha256()
    for d in digests:
        h.update(bytes.fromhex(d))
    return h.hexdigest()
