"""The learning phase (thesis 6.2): relation instances -> :class:`AffordanceModel`.

Per action, on the rows whose action it is:

1. relevant effect features by the 2 %/2 % rule (:mod:`.relevance`);
2. effect classes by the configured clusterer on the group-weighted relevant effects
   (:mod:`.weighting`), optionally with a "nothing happened" class and small classes
   merged (:mod:`.effect_classes`), ids renumbered ``0..K-1``, mean and medoid prototypes
   (:mod:`.prototypes`);
3. relevant entity features by ReliefF on a per-class subsample (:mod:`.relieff`);
4. the configured classifier from relevant entity features to effect id, with a held-out
   accuracy estimate (:mod:`.evaluation`), refitted on all the action's instances;
5. the configured effect predictor (:mod:`.effect_predictors`): how the effect of a
   predicted class is turned into the effect added to an entity (the thesis: its prototype).

The entity and effect matrices are read through :func:`affexp.data.matrix.read_block`
(a dataset's block-wise zarr views, or plain arrays): only one action's rows and only the
columns a step needs, so memory grows with one action's relevant block, never with the
whole ``N x F`` matrix. The clustering input is the largest: ``n_a x |relevant effect|``
float64 (640 MB for 10 000 instances of one action with 8 000 relevant features).
"""

from __future__ import annotations

import inspect
import time
import zlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from affexp.data.matrix import read_block
from affexp.errors import ConfigError, DataError
from affexp.features.layout import FeatureLayout
from affexp.learning import relevance, weighting
from affexp.learning.components import build_classifier, build_clusterer, build_effect_predictor, describe
from affexp.learning.effect_classes import effect_classes, null_mask
from affexp.learning.evaluation import fit_or_constant, held_out_scores
from affexp.learning.mirror import counting_mirrors, with_mirrors
from affexp.learning.model import ActionModel, AffordanceModel
from affexp.learning.prototypes import prototypes
from affexp.learning.relieff import relieff_weights, subsample_per_class
from affexp.learning.settings import LearnSettings
from affexp.progress import Progress
from affexp.types import ACTIONS

STEPS: tuple[str, ...] = ("relevant_effect", "clustering", "prototypes", "relieff", "classifier", "evaluation",
                          "effect_predictor")


def _seed(seed: int, action: str, stream: int) -> int:
    """Independent, order-free seed per (run seed, action, use)."""
    ss = np.random.SeedSequence([int(seed), zlib.crc32(action.encode()), stream])
    return int(ss.generate_state(1)[0])


def _ordered_actions(actions: np.ndarray) -> list[str]:
    present = {str(a) for a in np.unique(actions)}
    return [a for a in ACTIONS if a in present] + sorted(present - set(ACTIONS))


def _check_inputs(entities: np.ndarray, effects: np.ndarray, actions: np.ndarray, layout: FeatureLayout) -> None:
    n = len(actions)
    if n == 0:
        raise DataError("the dataset has no relation instances; run the collect stage first")
    for name, arr in (("entities", entities), ("effects", effects)):
        if arr.ndim != 2 or arr.shape != (n, layout.n_features):
            raise DataError(f"{name} have shape {arr.shape} but the dataset has {n} instances of "
                            f"{layout.n_features} features; the dataset is inconsistent, re-run collect")


def with_groups(features: np.ndarray, layout: FeatureLayout, groups: tuple[str, ...]) -> np.ndarray:
    """``features`` and every feature of the sensor ``groups`` (``learn.always_relevant``), sorted.

    ReliefF ranks ~35 k features by 20 samples per class; the rope's tension, the one
    feature that tells a loaded crane from an empty one, then falls outside lift's top 1 500
    in 4 of 6 models measured (ranks 1 135-2 275), and a box under an empty magnet gets
    the nearest neighbours of boxes under a loaded one, where lift does nothing.
    """
    if not groups:
        return features
    extra = np.flatnonzero(np.logical_or.reduce([layout.group_mask(g) for g in groups]))
    return np.union1d(features, extra).astype(np.int64)


def null_class(values: np.ndarray, rel_effect: np.ndarray, layout: FeatureLayout, labels: np.ndarray,
               settings: Any) -> int | None:
    """Id 0 when the classes have a "nothing happened" class (``learn.null_effect``), else None."""
    if settings.null_effect is None or rel_effect.size == 0 or not (labels == 0).any():
        return None
    null = null_mask(values, rel_effect, layout, settings.change_threshold, settings.null_effect)
    return 0 if null[labels == 0].mean() >= 0.5 else None


def fit_action(entities: np.ndarray, effects: np.ndarray, rows: np.ndarray, action: str, layout: FeatureLayout, *,
               clusterer: Mapping[str, Any], classifier: Mapping[str, Any], settings: LearnSettings, seed: int,
               timings: dict[str, float],
               effect_predictor: Mapping[str, Any] | str = "prototype") -> tuple[ActionModel, dict[str, Any]]:
    """Learn one action's affordances from its instances ``rows``; returns the model and its report."""
    n = len(rows)
    tick = time.perf_counter()

    def lap(step: str) -> None:
        nonlocal tick
        now = time.perf_counter()
        timings[step] = timings.get(step, 0.0) + now - tick
        tick = now

    counts = relevance.change_counts(effects, rows, relevance.max_changes(layout, settings.relevance_max_change),
                                     settings.change_threshold)
    rel_effect = relevance.relevant_features(counts, n, settings.instance_fraction)
    lap("relevant_effect")

    values = read_block(effects, rows, rel_effect)  # float32, as stored
    if not np.isfinite(values).all():
        raise DataError(f"effects of {action} contain NaN or infinite values; re-run collect (a physics blow-up?)")
    scaled = np.multiply(values, weighting.column_scale(layout, rel_effect, settings.group_weights,
                                                        settings.kind_weights), dtype=np.float64)

    def cluster(x: np.ndarray) -> np.ndarray:
        per = settings.instances_per_class
        est = build_clusterer(clusterer, _seed(seed, action, 0), len(x), None if per is None else len(x) // per)
        return np.asarray(est.fit_predict(x))

    # ids 0..K-1, empty clusters dropped; one "no effect" class if nothing was ever relevant
    labels = effect_classes(values, scaled, rel_effect, layout, cluster=cluster,
                            change_threshold=settings.change_threshold, null_effect=settings.null_effect,
                            min_class_size=settings.min_class_size)
    k = int(labels.max()) + 1
    lap("clustering")

    means, medoids, medoid_idx = prototypes(values, scaled, labels, k)
    lap("prototypes")

    weights = np.zeros(layout.n_features)
    rel_entity = np.zeros(0, dtype=np.int64)
    if k >= 2:
        rng = np.random.default_rng(_seed(seed, action, 1))
        sub = subsample_per_class(labels, settings.relieff.samples_per_class, rng)
        sample = read_block(entities, rows[sub])
        if not np.isfinite(sample).all():
            raise DataError(f"entities of {action} contain NaN or infinite values; re-run collect")
        weights = relieff_weights(sample, labels[sub], settings.relieff.n_neighbors)
        top = np.argsort(-weights, kind="stable")[: settings.relieff.n_features]
        rel_entity = np.sort(top).astype(np.int64)
    rel_entity = with_groups(rel_entity, layout, settings.always_relevant_for(action))
    lap("relieff")

    x = read_block(entities, rows, rel_entity).astype(np.float64)
    clf_seed = _seed(seed, action, 3)
    classifier = settings.classifier_for(action, classifier)

    def make() -> Any:
        return build_classifier(classifier, clf_seed)

    scores = held_out_scores(make, x, labels, k, holdout=settings.holdout, cv_folds=settings.cv_folds,
                             seed=_seed(seed, action, 2), class_weight=settings.class_weight)
    lap("evaluation")
    model_clf = fit_or_constant(make, x, labels, settings.class_weight)
    lap("classifier")
    kept = means if settings.prototype == "mean" else medoids
    predictor = build_effect_predictor(settings.effect_predictor_for(action, effect_predictor))
    inputs = np.asarray(predictor.input_features(rel_entity, rel_effect, layout), dtype=np.int64) \
        if hasattr(predictor, "input_features") else rel_entity
    xin = x if np.array_equal(inputs, rel_entity) else read_block(entities, rows, inputs)
    context: dict[str, Any] = {"relevant_entity": rel_entity, "relevant_effect": rel_effect, "layout": layout} \
        if hasattr(predictor, "input_features") else {}
    if "null_class" in inspect.signature(predictor.fit).parameters:
        context["null_class"] = null_class(values, rel_effect, layout, labels, settings)
    predictor.fit(xin, values, labels, kept, **context)
    del xin
    lap("effect_predictor")

    model = ActionModel(
        action=action, relevant_effect=rel_effect.astype(np.int64), relevant_entity=rel_entity, rows=np.asarray(rows),
        labels=labels, prototypes_mean=means, prototypes_medoid=medoids, medoid_rows=np.asarray(rows)[medoid_idx],
        prototype_kind=settings.prototype, classifier=model_clf, entity_weights=weights.astype(np.float32),
        effect_predictor=predictor, effect_inputs=np.asarray(getattr(predictor, "inputs_", rel_entity), dtype=np.int64),
    )
    report = {
        "instances": int(n),
        "relevant_effect_features": int(rel_effect.size),
        "relevant_effect_fraction": float(rel_effect.size / layout.n_features),
        "relevant_effect_groups": weighting.relevant_groups(layout, rel_effect),
        "relevant_entity_features": int(rel_entity.size),
        "relevant_entity_groups": weighting.relevant_groups(layout, rel_entity),
        "n_classes": k,
        "classifier": describe("classifier", classifier)["name"],
        "class_sizes": np.bincount(labels, minlength=k).tolist(),
        "evaluation": scores["method"],
        "accuracy": scores["accuracy"],
        "n_test": scores["n_test"],
        "confusion": scores["confusion"],
    }
    return model, report


def fit_affordance_model(entities: np.ndarray, effects: np.ndarray, actions: np.ndarray, layout: FeatureLayout, *,
                         clusterer: Mapping[str, Any], classifier: Mapping[str, Any],
                         settings: Mapping[str, Any] | LearnSettings | None, seed: int,
                         tracker: Any = None,
                         effect_predictor: Mapping[str, Any] | str = "prototype") -> AffordanceModel:
    """Learn every action's affordances. ``entities``/``effects`` are ``N x F`` (a dataset's
    block-wise views, memmaps or arrays: only the needed cells are read, see
    :func:`~affexp.data.matrix.read_block`), ``actions`` the ``N`` action names.

    ``model.timings`` holds the seconds spent in each step (summed over actions); it is
    not part of the saved model (so that the model hash only depends on data and seed).
    """
    s = settings if isinstance(settings, LearnSettings) else LearnSettings.from_mapping(settings)
    actions = np.asarray(actions).astype(str)
    _check_inputs(entities, effects, actions, layout)
    entities, effects, actions, mirrored = with_mirrors(entities, effects, actions, layout, s.mirror)
    timings: dict[str, float] = {step: 0.0 for step in STEPS}
    models: dict[str, ActionModel] = {}
    per_action: dict[str, Any] = {}
    start = time.perf_counter()
    order = _ordered_actions(actions)
    unknown = sorted(s.named_actions() - set(order))
    if unknown:
        raise ConfigError(f"learn's per-action settings (action_classifiers, action_effect_predictors, "
                          f"always_relevant) name action(s) {unknown} that the dataset does not have; "
                          f"its actions are {', '.join(order)}")
    for a, cfg in s.action_classifiers.items():
        build_classifier(cfg, 0)   # an unknown name or bad parameter fails before minutes of fitting
    for a in s.action_effect_predictors:
        build_effect_predictor(s.effect_predictor_for(a, effect_predictor))
    with Progress("learn", len(order), "actions", interval=0, bar=False) as progress:
        for a in order:
            rows = np.flatnonzero(actions == a)
            models[a], per_action[a] = fit_action(entities, effects, rows, a, layout, clusterer=clusterer,
                                                  classifier=classifier, settings=counting_mirrors(s, rows, mirrored),
                                                  seed=seed, timings=timings, effect_predictor=effect_predictor)
            progress.update(1, f"{a}: {len(rows)} instances, {per_action[a]['n_classes']} effect classes")
    timings["total"] = time.perf_counter() - start
    report = {"clusterer": describe("clusterer", clusterer), "classifier": describe("classifier", classifier),
              "effect_predictor": describe("effect_predictor", effect_predictor),
              "settings": s.to_dict(), "seed": int(seed), "layout_fingerprint": layout.fingerprint,
              "actions": per_action}
    model = AffordanceModel(layout, models, report)
    model.timings = timings
    if tracker is not None:
        tracker.log_metrics(model.metrics(), prefix="learn/")
        tracker.log_metrics({f"seconds/{k}": v for k, v in timings.items()}, prefix="learn/")
    return model
