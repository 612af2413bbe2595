"""The learn stage: a dataset of relation instances -> a saved, logged AffordanceModel.

``out_dir`` is this stage's cache directory (keyed by the dataset hash and the learn,
clusterer and classifier configs and seed). If it already holds a complete model, the
model is loaded (its content hash and feature layout checked) instead of refitted; either
way its metrics, figures and file are logged to the job's MLflow run.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from affexp.learning import figures
from affexp.learning.fit import fit_affordance_model
from affexp.learning.model import AffordanceModel
from affexp.learning.settings import LearnSettings
from affexp.stages.cache import is_complete, mark_complete
from affexp.tracking import Tracker

MODEL_FILE = "model.affexp"

log = logging.getLogger(__name__)


def object_positions(dataset: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """``(N x 2 positions, N box flags)`` of the first object of each row's scene, if known."""
    scenes, setting = getattr(dataset, "scenes", None), getattr(dataset, "setting", None)
    if scenes is None or setting is None:
        return None
    pos, box = [], []
    for s in np.asarray(setting):
        objects = scenes[int(s)].objects
        pos.append(objects[0].position if objects else (np.nan, np.nan))
        box.append(bool(objects) and objects[0].shape == "box")
    return np.asarray(pos, dtype=float), np.asarray(box)


def log_model(model: AffordanceModel, path: Path, tracker: Tracker, *, positions: Any = None,
              register_as: str | None = None) -> None:
    """Metrics (``learn/...``), report, class sizes, figures and the model file."""
    if not tracker.enabled:
        return
    log.info("learn: logging the model, its report and figures to MLflow")
    tracker.log_metrics(model.metrics(), prefix="learn/")
    tracker.log_dict(model.report, "learn/report.json")
    tracker.log_table({"action": [a for a in model.actions for _ in range(model[a].n_classes)],
                       "effect_id": [k for a in model.actions for k in range(model[a].n_classes)],
                       "size": [int(s) for a in model.actions for s in model[a].class_sizes]},
                      "learn/class_sizes.json")
    tracker.log_figure(figures.relevant_cells(model, "effect"), "learn/relevant_effect_cells.png")
    tracker.log_figure(figures.relevant_cells(model, "entity"), "learn/relevant_entity_cells.png")
    if "scan.mean" in {b.kind for b in model.layout.blocks}:
        pos, box = positions if positions is not None else (None, None)
        for a in model.actions:
            tracker.log_figure(figures.effect_classes(model, a, positions=pos, boxes=box),
                               f"learn/effect_classes_{a}.png")
    tracker.log_artifact(path, "model")
    if register_as:
        register_model(tracker, register_as)


def register_model(tracker: Tracker, name: str) -> str:
    """Register the run's ``model`` artifact as a new version of ``name``; returns the version."""
    from mlflow.exceptions import MlflowException

    try:
        tracker.client.create_registered_model(name)
    except MlflowException as exc:
        if getattr(exc, "error_code", "") != "RESOURCE_ALREADY_EXISTS":
            raise
    version = tracker.client.create_model_version(name, source=f"runs:/{tracker.run_id}/model", run_id=tracker.run_id)
    tracker.set_tags({"learn.registered_model": f"{name}/{version.version}"})
    return str(version.version)


def learn(dataset: Any, settings: Mapping[str, Any], clusterer_cfg: Mapping[str, Any], classifier_cfg: Mapping[str, Any],
          seed: int, out_dir: Path, *, tracker: Tracker,
          effect_predictor_cfg: Mapping[str, Any] | str = "prototype") -> AffordanceModel:
    """Fit (or reuse) the affordance model of ``dataset`` and log it."""
    s = LearnSettings.from_mapping(settings)
    out_dir = Path(out_dir)
    path = out_dir / MODEL_FILE
    cached = is_complete(out_dir)
    if cached:
        model = AffordanceModel.load(path, layout=dataset.layout)
    else:
        model = fit_affordance_model(dataset.entities, dataset.effects, dataset.actions, dataset.layout,
                                     clusterer=clusterer_cfg, classifier=classifier_cfg, settings=s, seed=int(seed),
                                     effect_predictor=effect_predictor_cfg)
        model.save(path)
    tracker.set_tags({"learn.cached": str(cached).lower(), "learn.model_hash": model.hash})
    if model.timings:
        tracker.log_metrics({f"seconds/{k}": v for k, v in model.timings.items()}, prefix="learn/")
    log_model(model, path, tracker, positions=object_positions(dataset),
              register_as=s.model_name if s.register_model else None)
    if not cached:
        mark_complete(out_dir, {"model_hash": model.hash, "model": MODEL_FILE})
    return model
