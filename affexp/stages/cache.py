"""Where a stage's output lives, keyed by the hash of the config it depends on.

A stage writes into ``<cache_dir>/<stage>/<hash>/``. It is complete only once its
``COMPLETE`` marker exists; the marker is written last (atomically), so a job killed at
any moment leaves a directory that the next run resumes or redoes, never one it takes as
finished. Jobs of a sweep that share a stage's config share its output, across runs too.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

# The helpers live at the bottom of the package; re-exported here for existing callers.
from affexp.files import atomic_file, atomic_write_bytes, atomic_write_text, config_hash, file_lock
from affexp.files import plain_config as _plain

__all__ = ["COMPLETE", "atomic_file", "atomic_write_bytes", "atomic_write_text", "config_hash", "is_complete",
           "mark_complete", "remove_if_unused", "stage_dir", "stage_lock"]

COMPLETE = "COMPLETE"


def stage_dir(cache_dir: str | Path, stage: str, parts: Mapping[str, Any]) -> Path:
    """``<cache_dir>/<stage>/<hash>``, created; ``parts`` is also saved there as config.json."""
    d = Path(cache_dir) / stage / config_hash(parts)
    d.mkdir(parents=True, exist_ok=True)
    cfg = d / "config.json"
    if not cfg.exists():
        # Written before the stage lock is taken, so its temporary file goes one folder up:
        # a job holding the lock removes every half-written ``.*.tmp`` inside ``d``.
        atomic_write_text(cfg, json.dumps(_plain(parts), sort_keys=True, indent=1, default=str), tmp_dir=d.parent)
    return d


#: What a stage folder holds before its stage has written anything.
_BOOKKEEPING = ("config.json", ".lock", ".collect.lock", ".store.lock")


def remove_if_unused(d: str | Path) -> bool:
    """Remove stage folder ``d`` if its stage wrote nothing into it (a config error found
    inside the stage): no empty cache folder is left behind. Returns whether it was removed."""
    import shutil

    d = Path(d)
    try:
        names = [p.name for p in d.iterdir()]
    except FileNotFoundError:
        return False
    if any(n not in _BOOKKEEPING and not (n.startswith(".") and n.endswith(".tmp")) for n in names):
        return False
    shutil.rmtree(d, ignore_errors=True)
    with suppress(OSError):
        d.parent.rmdir()  # <cache>/<stage>/, if that was its only folder
    return True


def is_complete(d: Path) -> bool:
    return (Path(d) / COMPLETE).exists()


def mark_complete(d: Path, summary: Mapping[str, Any] | None = None) -> None:
    atomic_write_text(Path(d) / COMPLETE, json.dumps(_plain(summary or {}), sort_keys=True, default=str))


@contextmanager
def stage_lock(d: str | Path) -> Iterator[None]:
    """Hold an exclusive lock on stage directory ``d``.

    Parallel sweep jobs that need the same stage output take turns: the first computes it,
    the others wait and then find it complete. The lock dies with its process, so a killed
    job never leaves the directory locked.
    """
    with file_lock(Path(d) / ".lock", waiting=f"another job is computing {d}; waiting for it"):
        yield
