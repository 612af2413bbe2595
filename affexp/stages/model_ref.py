"""``inputs.model=<ref>``: a learned model from a file, a folder or an MLflow run.

``ref`` is tried in this order:

1. a model file (``model.affexp``) or a folder holding exactly one (a learn stage's
   cache directory);
2. an MLflow run id (32 hex digits) in the configured tracking store, whose artifacts
   hold a model file: they are downloaded with ``MlflowClient`` and the model file
   found in them is loaded. ``runs:/<run id>[/<path>]`` names a run (and optionally the
   artifact folder to search) explicitly;
3. ``models:/<name>/<version>``: a version of a registered model (``learn.register_model``),
   i.e. the run it was registered from.

Anything else is a one-line :class:`~affexp.errors.DataError` saying what was tried.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Any

from affexp.errors import DataError

#: The learn stage's model file suffix.
MODEL_SUFFIX = ".affexp"
#: Where the learn stage logs its model file among a run's artifacts.
MODEL_ARTIFACT_DIR = "model"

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


def _from_run(run_id: str, artifact_path: str | None, cfg: Any) -> Any:
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    from affexp.learning.model import AffordanceModel

    uri = _tracking_uri(cfg)
    client = MlflowClient(tracking_uri=uri)
    try:
        client.get_run(run_id)
    except MlflowException:
        raise DataError(f"no MLflow run {run_id} in {uri}; check the run id or set tracking.uri") from None
    # The learn stage logs its file under "model/"; look there first, so that a run's large
    # artifacts (the rerun recording) are not downloaded just to find the model.
    folders = [artifact_path] if artifact_path else [MODEL_ARTIFACT_DIR, ""]
    with tempfile.TemporaryDirectory(prefix="affexp-model-") as tmp:
        for i, folder in enumerate(folders):
            try:
                local = Path(client.download_artifacts(run_id, folder, str(Path(tmp) / str(i))))
            except (MlflowException, OSError) as exc:
                if folder != folders[-1]:
                    continue
                raise DataError(f"cannot download the artifacts of MLflow run {run_id}: {exc}") from None
            if local.is_file() or sorted(local.rglob(f"*{MODEL_SUFFIX}")) or folder == folders[-1]:
                path = local if local.is_file() else _model_file_in(local, f"MLflow run {run_id}")
                return AffordanceModel.load(path)
    raise DataError(f"MLflow run {run_id} holds no model file")  # pragma: no cover - loop always returns


def _from_registry(ref: str, cfg: Any) -> Any:
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    name, _, version = ref[len("models:/"):].rpartition("/")
    if not name or not version.isdigit():
        raise DataError(f"inputs.model={ref!r}: write a registered model as models:/<name>/<version number>")
    uri = _tracking_uri(cfg)
    try:
        mv = MlflowClient(tracking_uri=uri).get_model_version(name, version)
    except MlflowException:
        raise DataError(f"no registered model {name!r} version {version} in {uri}; check `mlflow models` or the name") from None
    return _from_run(mv.run_id, MODEL_ARTIFACT_DIR, cfg)


def load_model_ref(ref: str, cfg: Any = None) -> Any:
    """The :class:`~affexp.learning.model.AffordanceModel` that ``ref`` names (see module doc)."""
    from affexp.learning.model import AffordanceModel

    ref = str(ref).strip()
    if ref.startswith("models:/"):
        return _from_registry(ref, cfg)
    if ref.startswith("runs:/"):
        run_id, _, sub = ref[len("runs:/"):].partition("/")
        return _from_run(run_id, sub or None, cfg)
    path = Path(ref).expanduser()
    if path.is_file():
        return AffordanceModel.load(path)
    if path.is_dir():
        return AffordanceModel.load(_model_file_in(path, f"folder {path}"))
    if _RUN_ID.match(ref):
        return _from_run(ref, None, cfg)
    raise DataError(f"inputs.model={ref!r} is neither a model file, a folder with one, nor an MLflow run id")
