"""The learn stage: a dataset of relation instances -> a saved, logged AffordanceModel.

``out_dir`` is this stage's cache directory (keyed by the dataset hash, the learn,
clusterer and classifier configs, the seed and the model file format). If it already holds
a complete model, the model is loaded (its content hash and feature layout checked) instead
of refitted; either way its metrics, figures and the model are logged to the job's MLflow
run - the model as an MLflow model (``runs:/<run id>/model``, see
:mod:`affexp.learning.mlflow_flavor`), registered as a new version of a registered model
when the job asks for it (``tracking.register_model``, not part of the cache key).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from affexp.learning import figures, mlflow_flavor
from affexp.learning.fit import STEPS, fit_affordance_model
from affexp.learning.model import AffordanceModel
from affexp.learning.settings import LearnSettings
from affexp.errors import DataError
from affexp.stages.cache import COMPLETE, is_complete, mark_complete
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


def log_model(model: AffordanceModel, tracker: Tracker, *, positions: Any = None, example: Any = None,
              register_as: str | None = None, path: Path | None = None) -> dict[str, str]:
    """Metrics (``learn/...``), report, class sizes, figures and the MLflow model (registered
    as a new version of ``register_as`` if given); returns :func:`mlflow_flavor.log_model`'s ids."""
    if not tracker.enabled:
        return {}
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
    info = mlflow_flavor.log_model(model, tracker, example=example, registered_model_name=register_as, data_file=path)
    tags = {"learn.model_id": info["model_id"], "learn.model_uri": info["model_uri"]}
    if info["registered"]:
        tags["learn.registered_model"] = info["registered"]
    tracker.set_tags(tags)
    return info


def learn(dataset: Any, settings: Mapping[str, Any], clusterer_cfg: Mapping[str, Any], classifier_cfg: Mapping[str, Any],
          seed: int, out_dir: Path, *, tracker: Tracker, register_as: str | None = None,
          effect_predictor_cfg: Mapping[str, Any] | str = "prototype") -> AffordanceModel:
    """Fit (or reuse) the affordance model of ``dataset`` and log it (registered as a new
    version of ``register_as``, if given)."""
    s = LearnSettings.from_mapping(settings)
    out_dir = Path(out_dir)
    path = out_dir / MODEL_FILE
    cached = is_complete(out_dir)
    if cached:
        try:
            model = AffordanceModel.load(path, layout=dataset.layout)
        except DataError as exc:  # a damaged cache is recomputed, not reported forever
            log.warning("learn: the cached model is damaged (%s); fitting it again", exc)
            (out_dir / COMPLETE).unlink(missing_ok=True)
            cached = False
    if not cached:
        model = fit_affordance_model(dataset.entities, dataset.effects, dataset.actions, dataset.layout,
                                     clusterer=clusterer_cfg, classifier=classifier_cfg, settings=s, seed=int(seed),
                                     effect_predictor=effect_predictor_cfg)
        model.save(path)
    tracker.set_tags({"learn.cached": str(cached).lower(), "learn.model_hash": model.hash})
    # The same names whether fitted or loaded (NaN: not fitted in this run).
    tracker.log_metrics({f"seconds/{k}": model.timings.get(k) for k in (*STEPS, "total")}, prefix="learn/")
    log_model(model, tracker, positions=object_positions(dataset), example=np.asarray(dataset.entities[:1]),
              register_as=register_as, path=path)
    if not cached:
        mark_complete(out_dir, {"model_hash": model.hash, "model": MODEL_FILE})
    return model
