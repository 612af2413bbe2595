"""``inputs.model=<ref>``: a learned model from a file, a folder or MLflow.

``ref`` may be

1. a model file (``model.affexp``);
2. a folder: an MLflow model directory (with an ``MLmodel`` file) or one holding exactly
   one model file (a learn stage's cache directory);
3. an MLflow model URI, as ``mlflow.pyfunc.load_model`` takes it: ``runs:/<run id>/model``,
   ``models:/<name>/<version>``, ``models:/<name>@<alias>``, ``models:/<model id>``; a bare
   run id (32 hex digits) means ``runs:/<run id>/model``.

URIs are resolved in the configured tracking store (``tracking.uri``) and downloaded by
MLflow; the model directory they name is then read by :func:`affexp.learning.mlflow_flavor.load`
(``MLmodel`` as plain data, then the ``affexp`` flavour's model file) - the same model file
and loader ``mlflow.pyfunc.load_model`` ends in. Anything else is a one-line :class:`~affexp.errors.DataError`.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Any

from affexp.errors import DataError

#: The learn stage's model file suffix.
MODEL_SUFFIX = ".affexp"

_RUN_ID = re.compile(r"^[0-9a-f]{32}$")


def _model_file_in(folder: Path, what: str) -> Path:
    found = sorted(folder.rglob(f"*{MODEL_SUFFIX}"))
    if not found:
        raise DataError(f"{what} holds no *{MODEL_SUFFIX} model file; point inputs.model at a learn stage's output")
    if len(found) > 1:
        names = ", ".join(str(p.relative_to(folder)) for p in found)
        raise DataError(f"{what} holds several model files ({names}); point inputs.model at one of them")
    return found[0]


def _tracking_uri(cfg: Any) -> str:
    from affexp.tracking import default_tracking_uri

    tracking = cfg.get("tracking") if cfg is not None else None
    uri = tracking.get("uri") if tracking is not None else None
    return str(uri) if uri else default_tracking_uri()


def load_folder(folder: Path) -> Any:
    """The model in a local folder: an MLflow model directory or a learn stage's folder."""
    from affexp.learning import mlflow_flavor
    from affexp.learning.model import AffordanceModel

    if (folder / mlflow_flavor.MLMODEL).is_file():
        return mlflow_flavor.load(folder)
    return AffordanceModel.load(_model_file_in(folder, f"folder {folder}"))


def resolve_uri(uri: str, client: Any) -> str:
    """The artifact location a ``runs:/`` or ``models:/`` URI names, looked up with ``client``.

    (MLflow's own resolver reads the *global* tracking URI; jobs use explicit clients.)
    """
    from affexp.learning.mlflow_flavor import ARTIFACT_NAME

    if uri.startswith("runs:/"):
        run_id, _, path = uri[len("runs:/"):].partition("/")
        run = client.get_run(run_id)
        name, _, rest = (path or ARTIFACT_NAME).partition("/")
        token = None
        while True:  # a logged model of that name from this run (MLflow 3), else the run's own artifacts
            page = client.search_logged_models([run.info.experiment_id], filter_string=f"name = '{name}'",
                                               page_token=token)
            for m in page:
                if m.source_run_id == run_id:
                    return _join(m.artifact_location, rest)
            token = page.token
            if not token:
                return _join(run.info.artifact_uri, path)
    body = uri[len("models:/"):].strip("/")
    if "@" in body:
        name, _, alias = body.partition("@")
        return client.get_model_version_download_uri(name, client.get_model_version_by_alias(name, alias).version)
    if "/" in body:
        name, _, version = body.rpartition("/")
        if version == "latest":
            versions = client.search_model_versions(f"name = '{name}'")
            if not versions:
                raise DataError(f"registered model {name!r} has no versions")
            version = str(max(int(v.version) for v in versions))
        return client.get_model_version_download_uri(name, version)
    return client.get_logged_model(body).artifact_location


def _join(base: str, path: str) -> str:
    return f"{base.rstrip('/')}/{path}" if path else base


def load_uri(uri: str, cfg: Any = None) -> Any:
    """The model an MLflow model URI names, downloaded from the configured tracking store."""
    from mlflow.artifacts import download_artifacts
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    from affexp.tracking import check_reachable

    tracking_uri = _tracking_uri(cfg)
    check_reachable(tracking_uri)
    client = MlflowClient(tracking_uri=tracking_uri, registry_uri=tracking_uri)
    with tempfile.TemporaryDirectory(prefix="affexp-model-") as tmp:
        try:
            location = resolve_uri(uri, client)
            local = download_artifacts(artifact_uri=location, dst_path=tmp, tracking_uri=tracking_uri)
        except MlflowException as exc:
            lines = str(exc).strip().splitlines()
            raise DataError(f"inputs.model={uri}: not found in {tracking_uri} ({lines[0] if lines else type(exc).__name__}); "
                            f"check the run id, model name and version, or set tracking.uri") from None
        except OSError as exc:
            raise DataError(f"inputs.model={uri}: cannot download it ({exc})") from None
        local_path = Path(local)
        return load_folder(local_path) if local_path.is_dir() else _load_file(local_path)


def _load_file(path: Path) -> Any:
    from affexp.learning.model import AffordanceModel

    return AffordanceModel.load(path)


def load_model_ref(ref: str, cfg: Any = None) -> Any:
    """The :class:`~affexp.learning.model.AffordanceModel` that ``ref`` names (see module doc)."""
    ref = str(ref).strip()
    if ref.startswith(("models:/", "runs:/")):
        return load_uri(ref, cfg)
    path = Path(ref).expanduser()
    if path.is_file():
        return _load_file(path)
    if path.is_dir():
        return load_folder(path)
    if _RUN_ID.match(ref):
        from affexp.learning.mlflow_flavor import ARTIFACT_NAME

        return load_uri(f"runs:/{ref}/{ARTIFACT_NAME}", cfg)
    raise DataError(f"inputs.model={ref!r} is neither a model file, a folder with one, an MLflow run id nor a "
                    f"runs:/ or models:/ URI")
