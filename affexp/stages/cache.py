"""Where a stage's output lives, keyed by the hash of the config it depends on.

A stage writes into ``<cache_dir>/<stage>/<hash>/``. It is complete only once its
``COMPLETE`` marker exists; the marker is written last (atomically), so a job killed at
any moment leaves a directory that the next run resumes or redoes, never one it takes as
finished. Jobs of a sweep that share a stage's config share its output, across runs too.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO, Any

COMPLETE = "COMPLETE"


def config_hash(parts: Mapping[str, Any]) -> str:
    """Stable short hash of plain (JSON-serialisable) config parts."""
    blob = json.dumps(_plain(parts), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _plain(value: Any) -> Any:
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(value, (DictConfig, ListConfig)):
            return OmegaConf.to_container(value, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def stage_dir(cache_dir: str | Path, stage: str, parts: Mapping[str, Any]) -> Path:
    """``<cache_dir>/<stage>/<hash>``, created; ``parts`` is also saved there as config.json."""
    d = Path(cache_dir) / stage / config_hash(parts)
    d.mkdir(parents=True, exist_ok=True)
    cfg = d / "config.json"
    if not cfg.exists():
        atomic_write_text(cfg, json.dumps(_plain(parts), sort_keys=True, indent=1, default=str))
    return d


def is_complete(d: Path) -> bool:
    return (Path(d) / COMPLETE).exists()


def mark_complete(d: Path, summary: Mapping[str, Any] | None = None) -> None:
    atomic_write_text(Path(d) / COMPLETE, json.dumps(_plain(summary or {}), sort_keys=True, default=str))


@contextmanager
def atomic_file(path: str | Path) -> Iterator[IO[bytes]]:
    """Stream into a temporary file beside ``path``; fsync and rename it over ``path`` on
    success, delete it on any error. Readers only ever see no file or the whole file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    with suppress(OSError):  # make the rename itself durable where supported
        dfd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_file`)."""
    with atomic_file(path) as f:
        f.write(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


@contextmanager
def stage_lock(d: str | Path) -> Iterator[None]:
    """Hold an exclusive lock on stage directory ``d``.

    Parallel sweep jobs that need the same stage output take turns: the first computes it,
    the others wait and then find it complete. The lock dies with its process, so a killed
    job never leaves the directory locked.
    """
    import fcntl

    Path(d).mkdir(parents=True, exist_ok=True)
    with open(Path(d) / ".lock", "a+") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)
