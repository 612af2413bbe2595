"""The model file format: a checked header, then a pickle.

::

    AFFEXP-MODEL 1\\n
    {"sha256": ..., "size": ..., "layout_fingerprint": ..., "actions": [...]}\\n
    <pickle payload>

The payload's size and SHA-256 are checked *before* it is unpickled, so a truncated
download or a flipped byte is a one-line :class:`~affexp.errors.DataError`, never a
pickle traceback or a silently different model. The check protects against accidents,
not attackers: only load model files you or your pipeline wrote.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from pathlib import Path
from typing import Any

from affexp.errors import DataError
from affexp.files import atomic_write_bytes

MAGIC = b"AFFEXP-MODEL 1\n"


def content_hash(payload: bytes) -> str:
    return hashlib.sha256(payload).hexdigest()


def dumps(state: Any) -> bytes:
    """The pickle payload of ``state`` (protocol fixed so the hash is reproducible)."""
    return pickle.dumps(state, protocol=5)


def write(path: str | Path, payload: bytes, header: dict[str, Any]) -> None:
    """Write header + payload atomically (a crash never leaves half a model at ``path``)."""
    head = dict(header, sha256=content_hash(payload), size=len(payload))
    atomic_write_bytes(path, MAGIC + json.dumps(head, sort_keys=True).encode() + b"\n" + payload)


def read(path: str | Path) -> tuple[dict[str, Any], bytes, Any]:
    """``(header, payload, unpickled state)``; any damage to the file raises :class:`DataError`."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"model file {path} does not exist; run the learn stage or fix the path")
    blob = path.read_bytes()
    if not blob.startswith(MAGIC):
        raise DataError(f"{path} is not an affexp model file (bad magic); point to a model.affexp written by learn")
    end = blob.find(b"\n", len(MAGIC))
    try:
        header = json.loads(blob[len(MAGIC):end]) if end > 0 else None
        expected_hash, expected_size = str(header["sha256"]), int(header["size"])
    except (ValueError, TypeError, KeyError):
        raise DataError(f"model file {path} has a damaged header; re-run the learn stage to rewrite it") from None
    payload = blob[end + 1:]
    if len(payload) != expected_size:
        raise DataError(f"model file {path} is truncated ({len(payload)} of {expected_size} payload bytes); "
                        f"re-copy it or re-run the learn stage")
    if content_hash(payload) != expected_hash:
        raise DataError(f"model file {path} is altered (content hash mismatch); re-copy it or re-run the learn stage")
    try:
        return header, payload, pickle.loads(payload)
    except Exception as exc:  # noqa: BLE001 - e.g. a class renamed since the model was written
        raise DataError(f"model file {path} cannot be loaded by this affexp version ({type(exc).__name__}: {exc}); "
                        f"re-run the learn stage") from None
