"""A single-file container of named numpy arrays plus JSON metadata, memory-mappable.

Why not ``.npz``: numpy cannot memory-map the members of a zip, and a compressed chunk
would have to be inflated into RAM to read one range image. Why not one ``.npy`` per
array: a chunk must appear on disk all at once (atomic rename of *one* file), so a job
killed mid-write never leaves a half chunk that looks whole.

Layout::

    b"AFXC" | version (u32 LE) | header length (u64 LE) | header (UTF-8 JSON) | padding
    array 0 | padding | array 1 | ...            (each array starts on a 64-byte boundary)

The header lists every array's dtype, shape, offset and CRC-32 (a check against damage,
not tampering: twice as fast as SHA-256; content hashes live in the dataset layer), the
total file size and free-form ``meta``. A truncated file is caught by its size, a damaged
one by the checksums (:func:`verify`), and in both cases the error names the file.
"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import DataError
from affexp.files import atomic_file

MAGIC = b"AFXC"
VERSION = 1
_ALIGN = 64
_PREFIX = struct.Struct("<4sIQ")


def _bytes(a: np.ndarray) -> np.ndarray:
    """The bytes of ``a`` as a flat uint8 view (a copy only if ``a`` is not contiguous)."""
    return np.ascontiguousarray(a).reshape(-1).view(np.uint8)


def _pad(n: int) -> int:
    return (-n) % _ALIGN


def write(path: str | Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> None:
    """Write ``arrays`` (C-contiguous copies where needed) and ``meta`` atomically."""
    path = Path(path)
    prepared = {name: np.ascontiguousarray(a) for name, a in arrays.items()}
    entries: dict[str, dict[str, Any]] = {}
    offset = 0
    for name, a in prepared.items():
        if a.dtype.hasobject:
            raise DataError(f"array {name!r} has dtype object; only numeric arrays can be stored in {path.name}")
        entries[name] = {"dtype": a.dtype.str, "shape": list(a.shape), "offset": offset, "nbytes": int(a.nbytes),
                         "crc32": zlib.crc32(_bytes(a))}
        offset += a.nbytes + _pad(a.nbytes)
    # The header records the data offsets relative to the data start, so its own length
    # does not depend on where the data begins.
    header: dict[str, Any] = {"arrays": entries, "meta": dict(meta), "data_bytes": offset}
    blob = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
    head_len = _PREFIX.size + len(blob)
    with atomic_file(path) as f:
        f.write(_PREFIX.pack(MAGIC, VERSION, len(blob)))
        f.write(blob)
        f.write(b"\0" * _pad(head_len))
        for a in prepared.values():
            f.write(_bytes(a))
            f.write(b"\0" * _pad(a.nbytes))


class Container:
    """A container opened for reading; arrays are memory-mapped on first access."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            size = self.path.stat().st_size
            with open(self.path, "rb") as f:
                prefix = f.read(_PREFIX.size)
                if len(prefix) < _PREFIX.size:
                    raise DataError(f"{self.path} is truncated (no header); delete it to re-create it")
                magic, version, blob_len = _PREFIX.unpack(prefix)
                if magic != MAGIC:
                    raise DataError(f"{self.path} is not an affexp chunk (bad magic); delete it to re-create it")
                if version != VERSION:
                    raise DataError(f"{self.path} has container version {version}, this affexp reads {VERSION}; "
                                    f"re-create the dataset")
                blob = f.read(blob_len)
        except FileNotFoundError:
            raise DataError(f"{self.path} is missing; re-run the collection to re-create it") from None
        if len(blob) < blob_len:
            raise DataError(f"{self.path} is truncated (header cut short); delete it to re-create it")
        try:
            header = json.loads(blob)
        except ValueError:
            raise DataError(f"{self.path} has a corrupt header; delete it to re-create it") from None
        head = _PREFIX.size + blob_len
        self._data_start = head + _pad(head)
        expected = self._data_start + int(header["data_bytes"])
        if size != expected:
            state = "truncated" if size < expected else "longer than its header says"
            raise DataError(f"{self.path} is {state} ({size} of {expected} bytes); delete it to re-create it")
        self.entries: dict[str, dict[str, Any]] = header["arrays"]
        self.meta: dict[str, Any] = header["meta"]
        self._cache: dict[str, np.ndarray] = {}

    def data_offset(self, name: str) -> int:
        """Byte offset of array ``name`` in the file."""
        return self._data_start + int(self.entries[name]["offset"])

    def names(self) -> list[str]:
        return list(self.entries)

    def __getitem__(self, name: str) -> np.ndarray:
        """The array ``name``, read-only and memory-mapped (zero-size arrays are in RAM)."""
        if name not in self._cache:
            try:
                e = self.entries[name]
            except KeyError:
                raise DataError(f"{self.path} has no array {name!r}; it holds {sorted(self.entries)}") from None
            dtype, shape = np.dtype(e["dtype"]), tuple(e["shape"])
            if e["nbytes"] == 0:
                arr = np.zeros(shape, dtype=dtype)
            else:
                arr = np.memmap(self.path, dtype=dtype, mode="r", offset=self._data_start + e["offset"], shape=shape)
            self._cache[name] = arr
        return self._cache[name]

    def verify(self) -> None:
        """Re-check every array's checksum; a mismatch is a :class:`DataError` naming the file and array."""
        for name, e in self.entries.items():
            if zlib.crc32(_bytes(self[name])) != e["crc32"]:
                raise DataError(f"{self.path} is corrupt (array {name!r} fails its checksum); delete it to re-create it")


def verify(path: str | Path) -> Container:
    """Open ``path`` and check its size and every checksum; returns the open container."""
    c = Container(path)
    c.verify()
    return c
