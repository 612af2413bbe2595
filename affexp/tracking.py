"""MLflow tracking: one run per Hydra job, driven through an explicit client.

Stages receive a :class:`Tracker` and never touch MLflow's global "active run", so
in-process multiruns and parallel jobs cannot log into each other's runs. A disabled
tracker (``Tracker.disabled()``) accepts every call and does nothing.

Metrics are prefixed by stage (``collect/instances``, ``learn/accuracy/move-forward``).
The default store is SQLite under ``runs/`` (no server needed); ``MLFLOW_TRACKING_URI`` or
``tracking.uri`` point at a real server.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from affexp.errors import ConfigError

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


class Tracker:
    """Logs to one MLflow run through ``MlflowClient`` (or nowhere, when disabled)."""

    def __init__(self, client: Any | None, run_id: str | None):
        self.client = client
        self.run_id = run_id

    @classmethod
    def disabled(cls) -> "Tracker":
        return cls(None, None)

    @classmethod
    def start(cls, uri: str, experiment: str, run_name: str | None = None,
              tags: Mapping[str, str] | None = None, parent_run_id: str | None = None) -> "Tracker":
        import logging

        from mlflow.tracking import MlflowClient

        # MLflow announces creating/upgrading the SQLite tables at INFO on every new store,
        # and logs a traceback for every "database is locked" that _retry then retries.
        logging.getLogger("alembic").setLevel(logging.WARNING)
        logging.getLogger("mlflow.store.db.utils").setLevel(logging.CRITICAL)
        check_reachable(uri)
        client = MlflowClient(tracking_uri=uri)
        exp_id = ensure_experiment(client, experiment)
        all_tags = dict(tags or {})
        if parent_run_id:
            all_tags["mlflow.parentRunId"] = parent_run_id
        run = _retry(lambda: client.create_run(exp_id, run_name=run_name, tags=all_tags))
        return cls(client, run.info.run_id)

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
            _retry(lambda chunk=items[i:i + 100]: self.client.log_batch(self.run_id, params=chunk))

    def log_metrics(self, metrics: Mapping[str, float], prefix: str = "", step: int | None = None) -> None:
        if not self.enabled:
            return
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        items = [Metric(f"{prefix}{k}".replace(" ", "_"), float(v), now, step or 0)
                 for k, v in flatten(metrics).items()
                 if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))]
        for i in range(0, len(items), 1000):
            _retry(lambda chunk=items[i:i + 1000]: self.client.log_batch(self.run_id, metrics=chunk))

    def set_tags(self, tags: Mapping[str, Any]) -> None:
        if not self.enabled:
            return
        from mlflow.entities import RunTag

        _retry(lambda: self.client.log_batch(self.run_id, tags=[RunTag(k, str(v)) for k, v in tags.items()]))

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

    def end(self, status: str = "FINISHED") -> None:
        if self.enabled:
            _retry(lambda: self.client.set_terminated(self.run_id, status=status))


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


def _artifact_root(client: Any) -> str | None:
    """Beside a SQLite store, artifacts go to ``mlartifacts/`` next to the .db file (not ./mlruns)."""
    uri = str(getattr(client, "tracking_uri", "") or "")
    if uri.startswith("sqlite:///"):
        return (Path(uri[len("sqlite:///"):]).parent / "mlartifacts").resolve().as_uri()
    return None


def _param_str(v: Any) -> str:
    s = str(v)
    return s if len(s) <= _MAX_PARAM else s[: _MAX_PARAM - 12] + "...truncated"


def _is_transient(exc: BaseException) -> bool:
    """MLflow's SQL store reports SQLite's "database is locked" (a parallel job writing)
    as an ``MlflowException`` with error code TEMPORARILY_UNAVAILABLE."""
    from mlflow.exceptions import MlflowException
    from mlflow.protos.databricks_pb2 import TEMPORARILY_UNAVAILABLE, ErrorCode

    return isinstance(exc, MlflowException) and exc.error_code == ErrorCode.Name(TEMPORARILY_UNAVAILABLE)


def _retry(fn: Any, attempts: int = 8, delay: float = 0.2) -> Any:
    """``fn()``, retried with exponential backoff while the store is temporarily unavailable."""
    import tenacity

    retrying = tenacity.Retrying(retry=tenacity.retry_if_exception(_is_transient),
                                 stop=tenacity.stop_after_attempt(attempts),
                                 wait=tenacity.wait_exponential(multiplier=delay, max=30), reraise=True)
    return retrying(fn)
