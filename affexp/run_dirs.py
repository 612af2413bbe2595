"""Output folders that no two jobs share, whatever the clock says.

``conf/config.yaml`` names a job's folder ``${affexp.unique_dir:runs/<date>/<time>}``: the
resolver returns the first of ``<time>``, ``<time>-1``, ``<time>-2``, ... that *it* creates
(``mkdir`` either creates a folder or fails, atomically, so two jobs started in the same
second - or on hosts whose clocks disagree, sharing one file system - each get their own).
Registered with ``use_cache=True`` like Hydra's ``now``, so a config resolves it once, and
Hydra copies that cache from the sweep's config into every job's (every job of a sweep
finds the same sweep folder, and its subfolder ``<job number>`` in it).
"""

from __future__ import annotations

import itertools
from pathlib import Path

from omegaconf import OmegaConf

RESOLVER = "affexp.unique_dir"


def unique_dir(base: str) -> str:
    """``base``, or ``base-1``, ``base-2``, ...: the first folder this call creates."""
    path = Path(str(base))
    path.parent.mkdir(parents=True, exist_ok=True)
    for n in itertools.count():
        candidate = path if n == 0 else path.with_name(f"{path.name}-{n}")
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        return str(candidate)
    raise AssertionError("unreachable")  # pragma: no cover


def register() -> None:
    """Make ``${affexp.unique_dir:...}`` available to Hydra's config (idempotent)."""
    if not OmegaConf.has_resolver(RESOLVER):
        OmegaConf.register_new_resolver(RESOLVER, unique_dir, use_cache=True)
