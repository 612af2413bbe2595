"""The learned affordances: per action, which features matter, the effect classes with
their prototypes, and the classifier from entity to effect class.

:class:`AffordanceModel` is what the planner uses (the :class:`~affexp.protocols.Predictor`
protocol): ``predict_action(action, entities)`` classifies a whole batch of entities at
once and returns each one's effect prototype, so that ``entity + prototype`` estimates
the entity perceived after the action (thesis 7.2).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import ConfigError, DataError
from affexp.features.layout import FeatureLayout
from affexp.learning import persistence
from affexp.learning.compact import CompactPredictor
from affexp.learning.report import summary_table
from affexp.learning.svc_fast import fast_predict


@dataclass(frozen=True)
class ActionPrediction:
    """For a batch of ``B`` entities: effect ids (``B``), prototypes and next entities (``B x F``)."""

    effect_id: np.ndarray
    prototype: np.ndarray
    next_entity: np.ndarray


@dataclass
class ActionModel:
    """Everything learned for one action.

    ``relevant_effect``/``relevant_entity`` are sorted feature indices; ``labels`` the
    effect id of each training instance (``rows`` are their dataset rows);
    ``prototypes_mean``/``prototypes_medoid`` are ``K x len(relevant_effect)`` in effect
    units, ``medoid_rows`` the dataset row of each medoid; ``prototype_kind`` says which
    of the two :attr:`prototypes` returns; ``entity_weights`` are the ReliefF weights of
    all entity features (zeros when there was a single class); ``effect_predictor`` turns
    entities and their predicted ids into effects (:mod:`affexp.learning.effect_predictors`;
    None: the prototypes, as in the thesis) and reads the entity features ``effect_inputs``
    (None: the relevant entity features, the classifier's inputs).
    """

    action: str
    relevant_effect: np.ndarray
    relevant_entity: np.ndarray
    rows: np.ndarray
    labels: np.ndarray
    prototypes_mean: np.ndarray
    prototypes_medoid: np.ndarray
    medoid_rows: np.ndarray
    prototype_kind: str
    classifier: Any
    entity_weights: np.ndarray
    effect_predictor: Any = None
    effect_inputs: np.ndarray | None = None

    @property
    def n_classes(self) -> int:
        return int(self.prototypes_mean.shape[0])

    @property
    def classes(self) -> np.ndarray:
        return np.arange(self.n_classes)

    @property
    def class_sizes(self) -> np.ndarray:
        return np.bincount(self.labels, minlength=self.n_classes)

    @property
    def prototypes(self) -> np.ndarray:
        return self.prototypes_medoid if self.prototype_kind == "medoid" else self.prototypes_mean

    @cached_property
    def reads(self) -> np.ndarray:
        """Sorted feature indices a prediction depends on: the classifier's inputs (the
        relevant entity features) and the effect predictor's (:attr:`effect_inputs`)."""
        if self.effect_inputs is None:
            return self.relevant_entity
        return np.union1d(self.relevant_entity, np.asarray(self.effect_inputs, dtype=np.int64)).astype(np.int64)

    @cached_property
    def _positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the classifier's and the effect predictor's inputs sit within :attr:`reads`."""
        inputs = self.relevant_entity if self.effect_inputs is None else np.asarray(self.effect_inputs, dtype=np.int64)
        return np.searchsorted(self.reads, self.relevant_entity), np.searchsorted(self.reads, inputs)

    def predict_ids(self, entities: np.ndarray) -> np.ndarray:
        """Effect ids of a ``B x F`` batch (only the columns :attr:`reads` are read)."""
        return self.classify(entities[:, self.reads])

    def classify(self, x: np.ndarray) -> np.ndarray:
        """Effect ids of a ``B x len(reads)`` batch of entities restricted to :attr:`reads`."""
        if len(x) == 0:
            return np.zeros(0, dtype=np.int64)
        x = np.asarray(x, dtype=np.float64)
        if self.effect_inputs is not None:
            x = x[:, self._positions[0]]
        fast = fast_predict(self.classifier, x)
        return (fast if fast is not None else np.asarray(self.classifier.predict(x))).astype(np.int64)

    def effect(self, ids: np.ndarray, x: np.ndarray, columns: np.ndarray | None = None) -> np.ndarray:
        """The predicted effect on the relevant effect features, ``B x len(relevant_effect)``,
        or only on the positions ``columns`` of ``relevant_effect``.

        ``ids`` are the predicted effect ids and ``x`` the same ``B`` entities restricted to
        :attr:`reads`. Every prediction (full or compact, atomic or macro) goes through here:
        the effect predictor's (entity-dependent) effect, or the class prototype when there is
        none (a model of the thesis' kind).
        """
        ids = np.asarray(ids, dtype=np.int64)
        if self.effect_predictor is None or len(ids) == 0:
            table = self.prototypes if columns is None else self.prototypes[:, columns]
            return table[ids]
        inputs = np.asarray(x, dtype=np.float64)[:, self._positions[1]]
        out = np.asarray(self.effect_predictor.predict(inputs, ids), dtype=np.float64)
        return out if columns is None else out[:, columns]

    def ranked_effect(self, x: np.ndarray, ranks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(effect ids, effects on the relevant effect features)`` of each entity's
        ``ranks[i]``-th most similar training instance (``x`` restricted to :attr:`reads`);
        only an effect predictor that keeps its instances (``neighbors``) can say."""
        ranked = getattr(self.effect_predictor, "predict_ranked", None)
        if ranked is None:
            raise ConfigError(f"{self.action}: effect_predictor "
                              f"{type(self.effect_predictor).__name__ if self.effect_predictor else 'prototype'} "
                              "keeps no training instances to replay plans with; use effect_predictor=neighbors "
                              "or set planner.min_agreement=null")
        labels, out = ranked(np.asarray(x, dtype=np.float64)[:, self._positions[1]], ranks)
        return np.asarray(labels, dtype=np.int64), np.asarray(out, dtype=np.float64)

    def effect_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Elementwise ``(low, high)`` over every effect the action can be predicted to have."""
        if self.effect_predictor is not None and hasattr(self.effect_predictor, "bounds_"):
            low, high = self.effect_predictor.bounds_
            return np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
        p = self.prototypes
        return p.min(axis=0), p.max(axis=0)


class AffordanceModel:
    """Per-action :class:`ActionModel` s over one feature layout; saves, loads, predicts."""

    def __init__(self, layout: FeatureLayout, models: Mapping[str, ActionModel], report: Mapping[str, Any]):
        self.layout = layout
        self.models = dict(models)
        self.actions: tuple[str, ...] = tuple(self.models)
        self.report: dict[str, Any] = dict(report)
        #: Seconds per learning step when the model was just fitted (not saved).
        self.timings: dict[str, float] = {}

    def __getitem__(self, action: str) -> ActionModel:
        try:
            return self.models[action]
        except KeyError:
            raise ConfigError(f"the model has no action {action!r}; its actions are {list(self.actions)}") from None

    # ------------------------------------------------------------ prediction
    def _batch(self, entities: np.ndarray) -> np.ndarray:
        e = np.asarray(entities)
        if e.ndim == 1:
            e = e[None, :]
        if e.ndim != 2 or e.shape[1] != self.layout.n_features:
            raise ConfigError(f"entities must be (B, {self.layout.n_features}) or ({self.layout.n_features},), "
                              f"got shape {np.shape(entities)}; is the feature extractor the one the model was learned with?")
        return e

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(effect ids (B,), effects (B, F))``: each entity's predicted effect prototype,
        zero outside the action's relevant effect features."""
        m = self[action]
        e = self._batch(entities)
        x = e[:, m.reads]
        ids = m.classify(x)
        dtype = e.dtype if np.issubdtype(e.dtype, np.floating) else np.float64
        effects = np.zeros(e.shape, dtype=dtype)
        effects[:, m.relevant_effect] = m.effect(ids, x)
        return ids, effects

    def predict_action_ranked(self, action: str, entities: np.ndarray,
                              ranks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Like :meth:`predict_action`, but each entity gets the real effect (and effect
        class) of its ``ranks[i]``-th most similar training instance of ``action``, not the
        classifier's prediction (:meth:`ActionModel.ranked_effect`)."""
        m = self[action]
        e = self._batch(entities)
        ids, eff = m.ranked_effect(e[:, m.reads], ranks)
        effects = np.zeros(e.shape, dtype=np.float64)
        effects[:, m.relevant_effect] = eff
        return ids, effects

    # Compact search states (the optional Predictor methods of affexp.protocols).
    def reads(self, action: str) -> np.ndarray:
        """Sorted feature indices :meth:`predict_action` reads for ``action``."""
        return self[action].reads

    def writes(self, action: str) -> np.ndarray:
        """Sorted feature indices where ``action``'s predicted effect can be non-zero."""
        return self[action].relevant_effect

    def compact(self, index: np.ndarray) -> CompactPredictor:
        """A predictor over entity vectors restricted to the sorted features ``index``
        (which must hold every action's :meth:`reads`); same ids, same effects there."""
        return CompactPredictor(self.models, index, self.layout.n_features)

    def predict(self, entities: np.ndarray) -> dict[str, ActionPrediction]:
        """For every action: effect ids, prototypes and next entities (``entity + prototype``)."""
        e = self._batch(entities)
        out = {}
        for a in self.actions:
            ids, effects = self.predict_action(a, e)
            out[a] = ActionPrediction(effect_id=ids, prototype=effects, next_entity=e + effects)
        return out

    def prototype(self, action: str, effect_id: int) -> np.ndarray:
        """The dense (``F``) prototype of one effect class of ``action``."""
        m = self[action]
        if not 0 <= int(effect_id) < m.n_classes:
            raise ConfigError(f"{action} has effect ids 0..{m.n_classes - 1}, got {effect_id}")
        out = np.zeros(self.layout.n_features)
        out[m.relevant_effect] = m.prototypes[int(effect_id)]
        return out

    def mean_effect(self, action: str) -> np.ndarray:
        """The dense (``F``) mean effect of ``action`` over its training instances (the class
        means weighted by class size); what the planner knows of what an action usually does."""
        m = self[action]
        out = np.zeros(self.layout.n_features)
        sizes = m.class_sizes.astype(np.float64)
        if m.relevant_effect.size and sizes.sum() > 0:
            out[m.relevant_effect] = sizes @ np.asarray(m.prototypes_mean, dtype=np.float64) / sizes.sum()
        return out

    def effect_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` (``F`` each): the elementwise extremes of every effect any action can
        be predicted to have, i.e. what one predicted step can change (informed planners prune with it)."""
        low = np.zeros(self.layout.n_features)
        high = np.zeros(self.layout.n_features)
        for m in self.models.values():
            if m.relevant_effect.size:
                lo, hi = m.effect_range()
                np.minimum.at(low, m.relevant_effect, lo)
                np.maximum.at(high, m.relevant_effect, hi)
        return low, high

    # ----------------------------------------------------------- persistence
    #: The ``kind`` of an affordance model file (see :mod:`affexp.learning.persistence`).
    FILE_KIND = "affordances"
    #: The dataclasses a model file may hold (a new *field* needs nothing; a new nested
    #: dataclass type is added here, as the file names dataclasses, never import paths).
    FILE_DATACLASSES: tuple[type, ...] = (ActionModel,)

    def _state(self) -> dict[str, Any]:
        return {"layout": self.layout.to_dict(), "models": list(self.models.values()), "report": self.report}

    @cached_property
    def _encoded(self) -> persistence.Encoded:
        return persistence.encode(self._state(), dataclass_types=self.FILE_DATACLASSES)

    @cached_property
    def _content_hash(self) -> str:
        return self._encoded.hash

    @property
    def hash(self) -> str:
        """Short content hash: equal for models fitted on the same data with the same seed."""
        return self._content_hash[:16]

    def save(self, path: str | Path) -> Path:
        """Write the model file (no pickle: see :mod:`affexp.learning.persistence`)."""
        return persistence.write(path, self._encoded, kind=self.FILE_KIND,
                                 header={"layout_fingerprint": self.layout.fingerprint, "actions": list(self.actions)})

    @classmethod
    def load(cls, path: str | Path, layout: FeatureLayout | None = None) -> "AffordanceModel":
        """Load a saved model; with ``layout``, refuse one learned on a different feature layout."""
        header, state, content_hash = persistence.read(path, kind=cls.FILE_KIND, dataclass_types=cls.FILE_DATACLASSES)
        model = cls(FeatureLayout.from_dict(state["layout"]), {m.action: m for m in state["models"]}, state["report"])
        model.__dict__["_content_hash"] = content_hash  # the hash is that of the file's content
        if header.get("layout_fingerprint") != model.layout.fingerprint:
            raise DataError(f"model file {path} has an inconsistent layout fingerprint; re-run the learn stage")
        if layout is not None:
            model.check_layout(layout)
        return model

    def check_layout(self, layout: FeatureLayout) -> None:
        if layout.fingerprint != self.layout.fingerprint:
            raise DataError(f"the model was learned on feature layout {self.layout.fingerprint} ({self.layout!r}) "
                            f"but the extractor gives {layout.fingerprint} ({layout!r}); re-run learn for these features")

    # ------------------------------------------------------------- reporting
    def metrics(self) -> dict[str, float]:
        """Flat numeric metrics (``relevant_effect_fraction/<action>``, ``accuracy/<action>``, ...)."""
        out: dict[str, float] = {}
        for a in self.actions:
            r = self.report["actions"][a]
            out[f"relevant_effect_fraction/{a}"] = r["relevant_effect_fraction"]
            out[f"relevant_entity_features/{a}"] = r["relevant_entity_features"]
            out[f"n_classes/{a}"] = r["n_classes"]
            out[f"accuracy/{a}"] = r["accuracy"]
            out[f"instances/{a}"] = r["instances"]
            for g, n in r["relevant_effect_groups"].items():
                out[f"relevant_effect_features/{a}/{g}"] = n
        return out

    def summary(self) -> str:
        return summary_table(self.report)

    def __repr__(self) -> str:
        classes = {a: m.n_classes for a, m in self.models.items()}
        return f"AffordanceModel({self.hash}, classes={classes})"
