"""The MLflow store itself: opening a SQLite store safely, checking that a server answers,
the experiment, and re-pointing a copied or moved store at its own artifacts.

Split from :mod:`affexp.tracking` (which re-exports these names) to keep each module to one
concern: this one talks to the store, that one to a run.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from affexp.errors import ConfigError


def store_setup_lock(uri: str) -> Any:
    """A lock beside a SQLite store while it is opened (MLflow creates and migrates its tables
    on first use, and two processes doing that at once fail); nothing for other stores."""
    from contextlib import nullcontext

    from affexp.files import file_lock

    db = _sqlite_path(uri)
    return file_lock(db.with_name(db.name + ".lock")) if db is not None else nullcontext()


def check_reachable(uri: str, timeout: float = 3.0) -> None:
    """Fail fast, in one line, when an MLflow server URI does not answer.

    MLflow's own client retries for minutes before giving up; a sweep should not hang.
    """
    if not uri.startswith(("http://", "https://")):
        return
    import urllib.error
    import urllib.request

    try:
        urllib.request.urlopen(uri.rstrip("/") + "/health", timeout=timeout)  # noqa: S310 - user's own server
    except urllib.error.HTTPError:
        return  # it answered (perhaps without /health): reachable
    except (OSError, ValueError) as exc:
        raise ConfigError(
            f"MLflow server {uri} is unreachable ({getattr(exc, 'reason', exc)}); start it "
            f"(mlflow server --host 127.0.0.1) or unset tracking.uri / MLFLOW_TRACKING_URI to use runs/mlflow.db"
        ) from None


def ensure_experiment(client: Any, name: str) -> str:
    """The id of experiment ``name``, created if missing (tolerates a concurrent creator)."""
    exp = client.get_experiment_by_name(name)
    if exp is not None:
        if exp.lifecycle_stage == "deleted":
            raise ConfigError(f"MLflow experiment {name!r} is deleted; restore it or set tracking.experiment")
        return exp.experiment_id
    try:
        return client.create_experiment(name, artifact_location=_artifact_root(client))
    except Exception:  # another job created it first
        exp = client.get_experiment_by_name(name)
        if exp is None:
            raise
        return exp.experiment_id


ARTIFACTS_DIR = "mlartifacts"


def _sqlite_path(uri: str) -> Path | None:
    return Path(uri[len("sqlite:///"):]) if uri.startswith("sqlite:///") else None


def _artifact_root(client: Any) -> str | None:
    """Beside a SQLite store, artifacts go to ``mlartifacts/`` next to the .db file (not ./mlruns)."""
    db = _sqlite_path(str(getattr(client, "tracking_uri", "") or ""))
    return (db.parent / ARTIFACTS_DIR).resolve().as_uri() if db is not None else None


#: Columns of MLflow's SQL schema that hold artifact locations (absolute URIs).
_LOCATION_COLUMNS = (("experiments", "artifact_location"), ("runs", "artifact_uri"),
                     ("logged_models", "artifact_location"), ("model_versions", "source"),
                     ("model_versions", "storage_location"))


def relocate_store(uri: str) -> str | None:
    """Make a copied or moved SQLite store write into its own folder; returns the old root, if moved.

    MLflow stores artifact locations as absolute URIs. affexp creates its experiments with
    ``<folder of the .db>/mlartifacts``; when such a location names another folder than the
    store's own, the store was copied or moved with its checkout (and ``mlartifacts/`` with
    it), and every location under the old root is rewritten to the same path under the new
    one - so a copy reads its own artifacts and never writes into the original tree.
    """
    db = _sqlite_path(uri)
    if db is None or not db.is_file():
        return None
    import sqlite3

    new_root = (db.parent / ARTIFACTS_DIR).resolve().as_uri()
    con = sqlite3.connect(db, timeout=60)
    try:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "experiments" not in tables:
            return None
        old_roots = {loc for (loc,) in con.execute("SELECT artifact_location FROM experiments")
                     if isinstance(loc, str) and loc.startswith("file://") and loc.rstrip("/").endswith("/" + ARTIFACTS_DIR)
                     and loc.rstrip("/") != new_root}
        with con:
            for old in sorted(old_roots):
                old = old.rstrip("/")
                for table, column in _LOCATION_COLUMNS:
                    if table in tables and column in {r[1] for r in con.execute(f"PRAGMA table_info({table})")}:
                        con.execute(f"UPDATE {table} SET {column} = ? || substr({column}, ?) "  # noqa: S608 - fixed names
                                    f"WHERE {column} = ? OR substr({column}, 1, ?) = ?",
                                    (new_root, len(old) + 1, old, len(old) + 1, old + "/"))
    finally:
        con.close()
    if old_roots:
        print(f"affexp: the MLflow store {db} was copied or moved; its artifact locations now point into "
              f"{db.parent / ARTIFACTS_DIR} instead of {', '.join(sorted(old_roots))}", file=sys.stderr)
        return sorted(old_roots)[0]
    return None

