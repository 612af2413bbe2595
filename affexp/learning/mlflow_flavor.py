"""The affordance model as an MLflow model: flavour ``affexp``, loadable with ``mlflow.pyfunc``.

The learn stage logs each model as an MLflow *logged model* named ``model`` of its run, so
``runs:/<run id>/model`` names it (and ``models:/<name>/<version>`` once registered). Its
directory::

    MLmodel                     flavours "affexp" and "python_function", signature, input example
    data/model.affexp           the model file (affexp.learning.persistence: no pickle inside)
    input_example.json, serving_input_example.json, requirements.txt, python_env.yaml, conda.yaml

``mlflow.pyfunc.load_model(uri).predict(entities)``: ``entities`` is a frame (or a dict of
arrays) with **one column per feature kind** of the model's layout (``scan.mean``,
``scan.phi_hist``, ``encoder.translation``, ...; ``model.layout.blocks``). A cell holds the
kind's values for one entity, row-major over its grid, so ``scan.mean[12,15]`` is element
``12 * 30 + 15`` of the ``scan.mean`` cell; a dict holds arrays shaped ``(B, *grid)``. The
signature lists the kinds as tensors with their grid shapes (per-feature columns would be
35 103 of them: a 5 MB MLmodel that takes seconds to parse and to check at every call). The
result is a frame with one row per action and entity: ``action``, ``entity`` (its row in
the input), ``effect_id`` and the predicted next entity in the same per-kind columns.
:func:`entities_frame` and :func:`entities_from` convert to and from an ``N x F`` matrix;
``loaded.get_raw_model()`` is the :class:`~affexp.learning.model.AffordanceModel` itself.

Why a ``loader_module`` flavour and not a pickled ``mlflow.pyfunc.PythonModel``: MLflow
saves a ``PythonModel`` with cloudpickle, and unpickling runs code. Here ``MLmodel`` names
this module and the data file; :func:`_load_pyfunc` reads the data file with affexp's own
loader. affexp itself (``inputs.model=``, the planner) reads ``MLmodel`` as plain YAML
(:func:`load`) and never imports what it names, while ``mlflow.pyfunc.load_model`` imports
the module ``MLmodel`` names: someone who can rewrite ``MLmodel`` can make *MLflow* load
something else (see the README's "What the model format protects against").
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import ConfigError, DataError
from affexp.features.layout import FeatureLayout
from affexp.learning.model import AffordanceModel

FLAVOR_NAME = "affexp"
#: The logged model's name: ``runs:/<run id>/model``.
ARTIFACT_NAME = "model"
DATA_FILE = "model.affexp"
MLMODEL = "MLmodel"


# -------------------------------------------------------------- input/output
def entities_frame(layout: FeatureLayout, entities: np.ndarray) -> Any:
    """``N x F`` entities as the prediction input frame (one column per feature kind)."""
    import pandas as pd

    e = np.atleast_2d(np.asarray(entities, dtype=np.float64))
    cols: dict[str, Any] = {}
    for b in layout.blocks:
        v = e[:, layout.slice(b.kind)]
        cols[b.kind] = v[:, 0] if not b.shape else list(v)
    return pd.DataFrame(cols)


def entities_from(layout: FeatureLayout, data: Any) -> np.ndarray:
    """The ``N x F`` matrix of a prediction input (a frame or a dict of arrays per kind)."""
    import pandas as pd

    if isinstance(data, pd.DataFrame):
        columns = {c: data[c].tolist() for c in data.columns}
    elif isinstance(data, Mapping):
        columns = dict(data)
    else:
        raise ConfigError(f"predict takes a frame or a dict with one column per feature kind "
                          f"({', '.join(b.kind for b in layout.blocks)}), got {type(data).__name__}")
    missing = [b.kind for b in layout.blocks if b.kind not in columns]
    if missing:
        raise ConfigError(f"the entities lack feature kind(s) {missing}; give one column per kind of "
                          f"{', '.join(b.kind for b in layout.blocks)}")
    parts = []
    n = None
    for b in layout.blocks:
        v = np.asarray(columns[b.kind], dtype=np.float64)
        rows = v.shape[0] if v.ndim else 1
        try:
            v = v.reshape(rows, b.size)
        except ValueError:
            raise ConfigError(f"feature kind {b.kind} needs {b.size} values per entity (grid {b.shape or 'scalar'}), "
                              f"got shape {np.shape(columns[b.kind])}") from None
        if n is not None and rows != n:
            raise ConfigError(f"feature kind {b.kind} has {rows} entities, the others {n}")
        n = rows
        parts.append(v)
    return np.concatenate(parts, axis=1)


def predictions_frame(model: AffordanceModel, entities: np.ndarray) -> Any:
    """One row per action and entity: action, entity, effect_id and the next entity per kind."""
    import pandas as pd

    layout = model.layout
    frames = []
    for action, p in model.predict(entities).items():
        f = entities_frame(layout, p.next_entity)
        f.insert(0, "effect_id", p.effect_id.astype(np.int64))
        f.insert(0, "entity", np.arange(len(p.effect_id), dtype=np.int64))
        f.insert(0, "action", action)
        frames.append(f)
    return pd.concat(frames, ignore_index=True)


def signature(layout: FeatureLayout) -> Any:
    from mlflow.models import ModelSignature
    from mlflow.types import ColSpec, Schema, TensorSpec
    from mlflow.types.schema import Array

    inputs = Schema([TensorSpec(np.dtype(np.float64), (-1, *b.shape), b.kind) for b in layout.blocks])
    outputs = Schema([ColSpec("string", "action"), ColSpec("long", "entity"), ColSpec("long", "effect_id"),
                      *(ColSpec(Array("double"), b.kind) if b.shape else ColSpec("double", b.kind)
                        for b in layout.blocks)])
    return ModelSignature(inputs, outputs)


def input_example(layout: FeatureLayout, entities: np.ndarray) -> dict[str, np.ndarray]:
    e = np.atleast_2d(np.asarray(entities, dtype=np.float64))
    return {b.kind: e[:, layout.slice(b.kind)].reshape(len(e), *b.shape) for b in layout.blocks}


# --------------------------------------------------------------- the pyfunc
class AffordancePyfunc:
    """What ``mlflow.pyfunc.load_model`` wraps: predicts with an :class:`AffordanceModel`."""

    def __init__(self, model: AffordanceModel):
        self.model = model

    def predict(self, model_input: Any, params: dict[str, Any] | None = None) -> Any:
        return predictions_frame(self.model, entities_from(self.model.layout, model_input))

    def get_raw_model(self) -> AffordanceModel:
        return self.model


def _load_pyfunc(data_path: str, model_config: Any = None) -> AffordancePyfunc:
    """MLflow's entry point (``loader_module``): ``data_path`` is ``<model dir>/data/model.affexp``."""
    return AffordancePyfunc(AffordanceModel.load(data_path))


# ------------------------------------------------------------ save and load
def _requirements() -> list[str]:
    out = []
    for dist in ("affexp", "mlflow", "numpy", "pandas", "scikit-learn", "skops"):
        try:
            out.append(f"{dist}=={metadata.version(dist)}")
        except metadata.PackageNotFoundError:  # pragma: no cover - a source checkout on sys.path
            out.append(dist)
    return out


def save_model(model: AffordanceModel, path: str | Path, *, example: np.ndarray | None = None,
               mlflow_model: Any = None, data_file: str | Path | None = None) -> Path:
    """Write the MLflow model directory of ``model`` at ``path`` (which must not exist);
    ``data_file``: ``model``'s file if it is already saved (copied instead of written again)."""
    import logging

    import mlflow.pyfunc
    from mlflow.models import Model

    logging.getLogger("mlflow.pyfunc").setLevel(logging.WARNING)  # "Validating input example ..." per job
    path = Path(path)
    mlflow_model = mlflow_model or Model()
    with tempfile.TemporaryDirectory(prefix="affexp-model-") as tmp:
        data = Path(data_file) if data_file is not None else model.save(Path(tmp) / DATA_FILE)
        mlflow_model.add_flavor(FLAVOR_NAME, data=f"data/{data.name}", model_hash=model.hash,
                                layout_fingerprint=model.layout.fingerprint, actions=list(model.actions),
                                affexp_version=_version("affexp"))
        mlflow.pyfunc.save_model(
            str(path), loader_module=__name__, data_path=str(data), mlflow_model=mlflow_model,
            signature=signature(model.layout),
            input_example=None if example is None else input_example(model.layout, example),
            pip_requirements=_requirements())
    return path


def load(model_dir: str | Path) -> AffordanceModel:
    """The model of a local MLflow model directory, reading ``MLmodel`` as data only."""
    import yaml

    model_dir = Path(model_dir)
    mlmodel = model_dir / MLMODEL
    try:
        conf = yaml.load(mlmodel.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        flavor = (conf.get("flavors") or {}).get(FLAVOR_NAME)
    except (OSError, yaml.YAMLError, AttributeError) as exc:
        raise DataError(f"{mlmodel} cannot be read ({type(exc).__name__}: {exc}); point inputs.model at an affexp model") from None
    if not isinstance(flavor, dict) or not isinstance(flavor.get("data"), str):
        flavors = ", ".join(sorted(conf.get("flavors") or {})) or "none"
        raise DataError(f"the MLflow model in {model_dir} is not an affexp model (flavours: {flavors}); "
                        f"point inputs.model at a model the learn stage logged")
    data = (model_dir / flavor["data"]).resolve()
    if not data.is_relative_to(model_dir.resolve()):
        raise DataError(f"{mlmodel} points its data outside the model directory ({flavor['data']}); refused")
    return AffordanceModel.load(data)


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:  # pragma: no cover
        return "unknown"


# ------------------------------------------------------------------ logging
def log_model(model: AffordanceModel, tracker: Any, *, example: np.ndarray | None = None,
              registered_model_name: str | None = None, data_file: str | Path | None = None) -> dict[str, str]:
    """Log ``model`` as the logged model ``model`` of the tracker's run (and register it).

    Through the tracker's own client (never MLflow's global active run). Returns
    ``{"model_id", "model_uri", "registered"}`` (``registered`` is ``name/version`` or '').
    """
    from mlflow.entities import LoggedModelOutput, LoggedModelStatus
    from mlflow.models import Model

    from affexp.tracking import retry_locked as db  # parallel sweep jobs share one SQLite store

    client, run_id = tracker.client, tracker.run_id
    run = db(lambda: client.get_run(run_id))
    source_tags = {k: v for k, v in run.data.tags.items() if k.startswith("mlflow.source.") or k == "mlflow.user"}
    logged = db(lambda: client.create_logged_model(
        experiment_id=run.info.experiment_id, name=ARTIFACT_NAME, source_run_id=run_id, model_type="affexp",
        tags={**source_tags, "affexp.model_hash": model.hash},
        params={"actions": ",".join(model.actions), "layout_fingerprint": model.layout.fingerprint,
                "clusterer": str(model.report.get("clusterer", {}).get("name", "")),
                "classifier": str(model.report.get("classifier", {}).get("name", ""))}))
    try:
        db(lambda: client.log_outputs(run_id, [LoggedModelOutput(logged.model_id, step=0)]))
        with tempfile.TemporaryDirectory(prefix="affexp-mlflow-model-") as tmp:
            mlflow_model = Model(artifact_path=logged.artifact_location, model_uuid=logged.model_id, run_id=run_id,
                                 model_id=logged.model_id)
            local = save_model(model, Path(tmp) / ARTIFACT_NAME, example=example, mlflow_model=mlflow_model,
                               data_file=data_file)
            client.log_model_artifacts(logged.model_id, str(local))
        db(lambda: client.finalize_logged_model(logged.model_id, LoggedModelStatus.READY))
    except BaseException:
        db(lambda: client.finalize_logged_model(logged.model_id, LoggedModelStatus.FAILED))
        raise
    out = {"model_id": logged.model_id, "model_uri": f"runs:/{run_id}/{ARTIFACT_NAME}", "registered": ""}
    if registered_model_name:
        out["registered"] = register(client, registered_model_name, logged.model_id, run_id)
    return out


def register(client: Any, name: str, model_id: str, run_id: str) -> str:
    """A new version of registered model ``name`` from logged model ``model_id``: ``name/version``."""
    from mlflow.exceptions import MlflowException

    from affexp.tracking import retry_locked as db

    try:
        db(lambda: client.create_registered_model(name))
    except MlflowException as exc:
        if getattr(exc, "error_code", "") not in ("RESOURCE_ALREADY_EXISTS", "ALREADY_EXISTS"):
            raise
    # The source is the logged model's storage location: given as models:/<id>, MLflow's
    # registry store would look the id up through the *global* tracking URI.
    source = db(lambda: client.get_logged_model(model_id)).artifact_location
    version = db(lambda: client.create_model_version(name, source=source, run_id=run_id, model_id=model_id))
    versions = [{"name": name, "version": str(version.version)}]
    existing = db(lambda: client.get_logged_model(model_id)).tags.get("mlflow.modelVersions")
    if existing:
        versions = json.loads(existing) + versions
    db(lambda: client.set_logged_model_tags(model_id, {"mlflow.modelVersions": json.dumps(versions)}))
    return f"{name}/{version.version}"
