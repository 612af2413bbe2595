"""Files every layer writes: config hashes, atomic writes and inter-process locks.

At the bottom of the package (it imports nothing from affexp), so ``collection/``,
``data/``, ``learning/`` and ``stages/`` all use the same helpers without importing upward.

* :func:`config_hash` - a stable short hash of plain config parts (stage cache keys).
* :func:`atomic_path` / :func:`atomic_file` / :func:`atomic_write_bytes` - write beside the
  target, fsync, rename over it: readers only ever see no file or the whole file, and a
  job killed mid-write leaves only a ``.<name>.*.tmp`` file that the next run removes.
* :func:`file_lock` - an exclusive lock between processes (``filelock``), released when
  its holder exits or dies.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO, Any

log = logging.getLogger(__name__)


def plain_config(value: Any) -> Any:
    """OmegaConf nodes, mappings and sequences as plain JSON-able Python values."""
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(value, (DictConfig, ListConfig)):
            return OmegaConf.to_container(value, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf comes with hydra-core
        pass
    if isinstance(value, Mapping):
        return {str(k): plain_config(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_config(v) for v in value]
    return value


def without_empty(d: Mapping[str, Any], keys: tuple[str, ...]) -> dict[str, Any]:
    """``d`` without those of ``keys`` whose value is empty (``[]``, ``{}``, false or null).

    A setting added to a cache key later is left out while it does nothing, so the outputs
    stored before it existed keep their key."""
    return {k: v for k, v in d.items() if not (k in keys and not v)}


def config_hash(parts: Mapping[str, Any]) -> str:
    """Stable short hash of plain (JSON-serialisable) config parts."""
    blob = json.dumps(plain_config(parts), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@contextmanager
def atomic_path(path: str | Path, tmp_dir: str | Path | None = None) -> Iterator[Path]:
    """A temporary path beside ``path`` (or in ``tmp_dir``, on the same file system) to write
    (by any means, e.g. a numpy memmap); on success it is fsynced and renamed over ``path``,
    on any error deleted."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=tmp_dir or path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with suppress(FileNotFoundError):
            tmp.unlink()
        raise
    with suppress(OSError):  # make the rename itself durable where supported
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


@contextmanager
def atomic_file(path: str | Path, tmp_dir: str | Path | None = None) -> Iterator[IO[bytes]]:
    """A binary file object to stream into; it appears at ``path`` whole, or not at all."""
    with atomic_path(path, tmp_dir) as tmp, open(tmp, "wb") as f:
        yield f
        f.flush()


def atomic_write_bytes(path: str | Path, data: bytes, tmp_dir: str | Path | None = None) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`)."""
    with atomic_file(path, tmp_dir) as f:
        f.write(data)


def atomic_write_text(path: str | Path, text: str, tmp_dir: str | Path | None = None) -> None:
    atomic_write_bytes(path, text.encode(), tmp_dir)


@contextmanager
def file_lock(path: str | Path, waiting: str | None = None) -> Iterator[None]:
    """Hold the exclusive lock file ``path`` (created if missing) for the ``with`` block.

    If another process holds it and ``waiting`` is given, that message is logged once
    before waiting. Each lock file is taken once per process at a time: nest two
    different files, never the same one.
    """
    from filelock import FileLock, Timeout

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(str(path))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        if waiting:
            log.info(waiting)
        lock.acquire()
    try:
        yield
    finally:
        lock.release()
