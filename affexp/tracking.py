"""MLflow tracking: one run per Hydra job, driven through an explicit client.

Stages receive a :class:`Tracker` and never touch MLflow's global "active run", so
in-process multiruns and parallel jobs cannot log into each other's runs. A disabled
tracker (``Tracker.disabled()``) accepts every call and does nothing.

Metrics are prefixed by stage (``collect/instances``, ``learn/accuracy/move-forward``).
A value that does not exist in a run (an accuracy with too few instances, a rate over no
scenarios) is logged as NaN, so every run of a stage has the same metric names.
The default store is SQLite under ``runs/`` (no server needed), with its artifacts in
``runs/mlartifacts/`` beside it; a store that was copied or moved with its checkout is
re-pointed at its own artifacts before use (:func:`affexp.tracking_store.relocate_store`). ``MLFLOW_TRACKING_URI``
or ``tracking.uri`` point at a real server.
"""

from __future__ import annotations

import getpass
import json
import math
import os
import subprocess
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit, urlunsplit

from affexp.errors import ConfigError
from affexp.tracking_store import (  # noqa: F401 - re-exported: the store's side of tracking
    ARTIFACTS_DIR,
    check_reachable,
    ensure_experiment,
    relocate_store,
    store_setup_lock,
)

# MLflow refuses param values longer than this; longer ones are truncated with a marker.
_MAX_PARAM = 6000


def default_tracking_uri(root: Path | None = None) -> str:
    """``$MLFLOW_TRACKING_URI`` if set, else ``sqlite:///<root>/runs/mlflow.db``."""
    env = os.environ.get("MLFLOW_TRACKING_URI")
    if env:
        return env
    root = Path.cwd() if root is None else root
    (root / "runs").mkdir(parents=True, exist_ok=True)
    return f"sqlite:///{(root / 'runs' / 'mlflow.db').resolve()}"


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``; lists are kept as their string form."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def metric_key(name: str) -> str:
    """An MLflow metric name for ``name``: MLflow allows neither spaces here nor ``+``, so a
    space becomes ``_`` and a sequence behaviour's ``+`` becomes ``_then_``
    (``accuracy/turn-left_then_move-forward``)."""
    return name.replace(" ", "_").replace("+", "_then_")


class Tracker:
    """Logs to one MLflow run through ``MlflowClient`` (or nowhere, when disabled)."""

    def __init__(self, client: Any | None, run_id: str | None, experiment_id: str | None = None):
        self.client = client
        self.run_id = run_id
        self.experiment_id = experiment_id

    @classmethod
    def disabled(cls) -> "Tracker":
        return cls(None, None)

    @classmethod
    def start(cls, uri: str, experiment: str, run_name: str | None = None,
              tags: Mapping[str, str] | None = None, parent_run_id: str | None = None) -> "Tracker":
        import logging

        from mlflow.tracking import MlflowClient

        # MLflow announces creating/upgrading the SQLite tables at INFO on every new store,
        # and logs a traceback for every "database is locked" that retry_locked then retries.
        logging.getLogger("alembic").setLevel(logging.WARNING)
        logging.getLogger("mlflow.store.db.utils").setLevel(logging.CRITICAL)
        check_reachable(uri)
        try:
            with store_setup_lock(uri):  # parallel jobs on a new SQLite file: one creates its tables
                relocate_store(uri)
                client = MlflowClient(tracking_uri=uri)
                exp_id = ensure_experiment(client, experiment)
            end_orphaned_runs(client, exp_id)
            all_tags = {**dict(tags or {}), **process_tags()}
            if parent_run_id:
                all_tags["mlflow.parentRunId"] = parent_run_id
            run = retry_locked(lambda: client.create_run(exp_id, run_name=run_name, tags=all_tags))
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001 - any store MLflow cannot use is the user's tracking.uri
            raise ConfigError(f"tracking.uri={uri} is not an MLflow tracking store MLflow can use "
                              f"({_first_line(exc)}); give an MLflow server (http://host:port), a sqlite:/// "
                              f"path or a folder, or unset it to use runs/mlflow.db") from None
        return cls(client, run.info.run_id, exp_id)

    @property
    def enabled(self) -> bool:
        return self.client is not None

    # ------------------------------------------------------------- logging
    def log_params(self, params: Mapping[str, Any]) -> None:
        if not self.enabled:
            return
        from mlflow.entities import Param

        items = [Param(k, _param_str(v)) for k, v in flatten(params).items()]
        for i in range(0, len(items), 100):  # MLflow caps a batch at 100 params
            retry_locked(lambda chunk=items[i:i + 100]: self.client.log_batch(self.run_id, params=chunk))

    def log_metrics(self, metrics: Mapping[str, float | None], prefix: str = "", step: int | None = None) -> None:
        """Numeric values (``None``, NaN and infinities as NaN: "absent"); other values are skipped."""
        self.log_steps({k: {step or 0: v} for k, v in flatten(metrics).items()}, prefix=prefix)

    def log_steps(self, series: Mapping[str, Mapping[int, float | None]], prefix: str = "") -> None:
        """Metrics with a value per step: ``{"plan/expanded": {0: 1.0, 1: 5.0, ...}}``."""
        if not self.enabled:
            return
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        items = [Metric(metric_key(f"{prefix}{k}"), _metric_value(v), now, int(step))
                 for k, steps in series.items() for step, v in steps.items()
                 if v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))]
        for i in range(0, len(items), 1000):
            retry_locked(lambda chunk=items[i:i + 1000]: self.client.log_batch(self.run_id, metrics=chunk))

    def set_tags(self, tags: Mapping[str, Any]) -> None:
        if not self.enabled:
            return
        from mlflow.entities import RunTag

        retry_locked(lambda: self.client.log_batch(self.run_id, tags=[RunTag(k, str(v)) for k, v in tags.items()]))

    def log_artifact(self, path: str | Path, artifact_path: str | None = None) -> None:
        if not self.enabled:
            return
        path = Path(path)
        if path.is_dir():
            self.client.log_artifacts(self.run_id, str(path), artifact_path)
        else:
            self.client.log_artifact(self.run_id, str(path), artifact_path)

    def log_figure(self, figure: Any, artifact_file: str) -> None:
        if self.enabled:
            self.client.log_figure(self.run_id, figure, artifact_file)
        import matplotlib.pyplot as plt

        plt.close(figure)

    def log_dict(self, data: Any, artifact_file: str) -> None:
        if self.enabled:
            self.client.log_dict(self.run_id, data, artifact_file)

    def log_table(self, data: Mapping[str, list[Any]], artifact_file: str) -> None:
        if self.enabled:
            import pandas as pd

            self.client.log_table(self.run_id, pd.DataFrame(dict(data)), artifact_file)

    def log_dataset(self, name: str, digest: str, *, instances: int, source: Mapping[str, Any],
                    context: str = "training", profile: Mapping[str, Any] | None = None) -> None:
        """The run's input dataset (``mlflow.log_input``): name, digest, size and the config it came from."""
        if not self.enabled:
            return
        from mlflow.entities import Dataset, DatasetInput, InputTag

        dataset = Dataset(name=name, digest=str(digest)[:36], source_type="code",
                          source=json.dumps({"tags": _plain_json(source)}, sort_keys=True, default=str),
                          profile=json.dumps({"num_instances": int(instances), "digest": str(digest),
                                              **_plain_json(profile or {})}, sort_keys=True, default=str))
        tags = [InputTag("mlflow.data.context", context)]

        def log() -> None:
            self.client.log_inputs(self.run_id, datasets=[DatasetInput(dataset, tags)])

        try:
            retry_locked(log)
        except Exception as exc:  # noqa: BLE001
            # Parallel sweep jobs sharing one dataset: MLflow's get-or-create of the dataset
            # row races; the loser's transaction is rolled back, and now the row exists.
            if "UNIQUE constraint failed" not in str(exc) and "IntegrityError" not in type(exc).__name__:
                raise
            retry_locked(log)

    def end(self, status: str = "FINISHED") -> None:
        if self.enabled:
            retry_locked(lambda: self.client.set_terminated(self.run_id, status=status))

    def discard(self, reason: str) -> None:
        """End the run and move it to MLflow's trash (``mlflow gc`` deletes it, ``restore_run``
        brings it back): a job that stopped at a config error was no real attempt."""
        if self.enabled:
            self.set_tags({"affexp.config_error": reason[:5000]})
            retry_locked(lambda: self.client.set_terminated(self.run_id, status="FAILED"))
            retry_locked(lambda: self.client.delete_run(self.run_id))


# ------------------------------------------------------- runs of dead jobs
HOST_TAG, PID_TAG, STARTED_TAG = "affexp.host", "affexp.pid", "affexp.pid_started"


def _process_started(pid: int) -> str | None:
    """When process ``pid`` started (to tell a reused pid), or None if it does not exist."""
    try:
        import psutil

        return f"{psutil.Process(pid).create_time():.2f}"
    except ImportError:  # pragma: no cover - psutil comes with rerun-sdk
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None
        except PermissionError:
            pass
        return ""
    except Exception:  # noqa: BLE001 - psutil.NoSuchProcess, AccessDenied
        return None


def process_tags() -> dict[str, str]:
    """Which process owns a run: this host, pid and the pid's start time."""
    import socket

    return {HOST_TAG: socket.gethostname(), PID_TAG: str(os.getpid()),
            STARTED_TAG: _process_started(os.getpid()) or ""}


def end_orphaned_runs(client: Any, experiment_id: str) -> int:
    """Mark KILLED the RUNNING runs of this host whose process is gone (``kill -9``, a power
    cut: nothing in the job could end its run). Returns how many."""
    import socket

    host = socket.gethostname().replace("'", "")
    runs = retry_locked(lambda: client.search_runs(
        [experiment_id], filter_string=f"attributes.status = 'RUNNING' and tags.`{HOST_TAG}` = '{host}'",
        max_results=1000))
    ended = 0
    for run in runs:
        tags = run.data.tags
        try:
            pid = int(tags.get(PID_TAG, ""))
        except ValueError:
            continue
        started = _process_started(pid)
        if started is not None and (not started or not tags.get(STARTED_TAG) or started == tags[STARTED_TAG]):
            continue  # its process is alive
        retry_locked(lambda r=run: client.set_tag(r.info.run_id, "affexp.ended_by",
                                                  f"a later job: process {pid} on {host} had died"))
        retry_locked(lambda r=run: client.set_terminated(r.info.run_id, status="KILLED"))
        ended += 1
    return ended



# ------------------------------------------------------------ tags and hints
def source_tags(entry_point: str = "affexp") -> dict[str, str]:
    """MLflow's standard source tags: user, source name and type, git commit of affexp's checkout."""
    tags = {"mlflow.user": _user(), "mlflow.source.type": "LOCAL", "mlflow.source.name": entry_point}
    commit = _git(["rev-parse", "HEAD"])
    if commit:
        tags["mlflow.source.git.commit"] = commit
        if _git(["status", "--porcelain", "--untracked-files=no"]):
            tags["affexp.git_dirty"] = "true"
    return tags


def _user() -> str:
    try:
        return getpass.getuser()
    except Exception:  # noqa: BLE001 - no user name in some containers
        return "unknown"


def _git(args: list[str]) -> str:
    try:
        out = subprocess.run(["git", *args], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def ui_hint(uri: str, experiment_id: str | None, run_id: str | None) -> str:
    """Where to look at a run, right for the kind of tracking URI it went to."""
    run = f"#/experiments/{experiment_id}/runs/{run_id}" if experiment_id and run_id else ""
    scheme = urlsplit(uri).scheme
    if scheme in ("http", "https"):
        return f"MLflow run {run_id}: {uri.rstrip('/')}/{run}"
    if uri.split(":", 1)[0].startswith("databricks"):  # "databricks", "databricks://profile"
        return f"MLflow run {run_id} in the Databricks workspace ({_hide_password(uri)})"
    store = uri if scheme else Path(uri).resolve().as_uri()  # a plain path is a file store
    serve = f"mlflow ui --backend-store-uri {_hide_password(store)} --host 127.0.0.1 --port 5000"
    return f"MLflow run {run_id}: {serve}, then open http://127.0.0.1:5000/{run}"


def _hide_password(uri: str) -> str:
    parts = urlsplit(uri)
    if parts.password:
        netloc = f"{parts.username}:***@{parts.hostname}" + (f":{parts.port}" if parts.port else "")
        return urlunsplit(parts._replace(netloc=netloc))
    return uri


def _first_line(exc: BaseException) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[0][:160] if lines else type(exc).__name__


def _metric_value(v: float | None) -> float:
    return float(v) if v is not None and math.isfinite(float(v)) else math.nan


def _plain_json(d: Mapping[str, Any]) -> dict[str, Any]:
    return json.loads(json.dumps(dict(d), default=str))


def _param_str(v: Any) -> str:
    s = str(v)
    return s if len(s) <= _MAX_PARAM else s[: _MAX_PARAM - 12] + "...truncated"


def _is_transient(exc: BaseException) -> bool:
    """MLflow's SQL store reports SQLite's "database is locked" (a parallel job writing)
    as an ``MlflowException`` with error code TEMPORARILY_UNAVAILABLE."""
    from mlflow.exceptions import MlflowException
    from mlflow.protos.databricks_pb2 import TEMPORARILY_UNAVAILABLE, ErrorCode

    return isinstance(exc, MlflowException) and exc.error_code == ErrorCode.Name(TEMPORARILY_UNAVAILABLE)


def retry_locked(fn: Any, attempts: int = 8, delay: float = 0.2) -> Any:
    """``fn()``, retried with exponential backoff while the store is temporarily unavailable."""
    import tenacity

    retrying = tenacity.Retrying(retry=tenacity.retry_if_exception(_is_transient),
                                 stop=tenacity.stop_after_attempt(attempts),
                                 wait=tenacity.wait_exponential(multiplier=delay, max=30), reraise=True)
    return retrying(fn)
