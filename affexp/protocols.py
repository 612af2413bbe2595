"""The five extension points.

A plugin provides a class (or factory) registered under one of the entry-point groups in
:mod:`affexp.registry`; the registry calls it with the keyword arguments of its Hydra
config node (everything but ``name``). These protocols say what the object must offer.

Clusterers, classifiers and feature extractors follow scikit-learn's estimator contract:
``__init__`` stores its keyword arguments unchanged, learned state ends in ``_``, ``fit``
returns ``self``. ``sklearn.cluster.KMeans`` and ``sklearn.svm.SVC`` satisfy the protocols
as they are. :mod:`affexp.testing` has a conformance check for each protocol.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from affexp.types import GroundTruth, Observation, Plan, Scene

if TYPE_CHECKING:
    from affexp.features.layout import FeatureLayout
    from affexp.planning.goals import Goal
    from affexp.recording import Recorder


@runtime_checkable
class Simulator(Protocol):
    """A world with one robot that can be reset to a scene, act and perceive.

    ``reset`` builds ``scene`` from scratch and seeds every random source (sensor noise)
    with ``seed``, so that the same scene and seed give bit-identical observations.
    ``save_state``/``restore_state`` snapshot and restore the full dynamic state quickly
    (every action of an interaction starts from the same state). ``act`` runs one of
    ``actions`` to completion and returns the ground truth after it; it never raises on a
    physics blow-up but reports ``unstable=True``.
    """

    actions: tuple[str, ...]

    def reset(self, scene: Scene, seed: int = 0) -> GroundTruth: ...

    def observe(self) -> Observation: ...

    def act(self, action: str) -> GroundTruth: ...

    def ground_truth(self) -> GroundTruth: ...

    def save_state(self) -> Any: ...

    def restore_state(self, state: Any) -> None: ...

    def set_recorder(self, recorder: "Recorder | None") -> None: ...

    def close(self) -> None: ...


@runtime_checkable
class FeatureExtractor(Protocol):
    """Turns observations into fixed-length feature vectors.

    ``fit`` needs no data in the common, stateless case (it may inspect one observation
    to learn the image size) and sets ``layout_``; ``transform`` maps a sequence of
    observations to an ``N x layout_.n_features`` float array.
    """

    def fit(self, observations: Sequence[Observation], y: Any = None) -> "FeatureExtractor": ...

    def transform(self, observations: Sequence[Observation]) -> np.ndarray: ...

    layout_: "FeatureLayout"


@runtime_checkable
class Clusterer(Protocol):
    """Groups effect vectors. Any scikit-learn clusterer with ``fit_predict`` fits."""

    def fit(self, X: np.ndarray, y: Any = None) -> "Clusterer": ...

    def fit_predict(self, X: np.ndarray, y: Any = None) -> np.ndarray: ...

    def get_params(self, deep: bool = True) -> dict[str, Any]: ...


@runtime_checkable
class Classifier(Protocol):
    """Maps filtered entity vectors to effect ids. Any scikit-learn classifier fits."""

    def fit(self, X: np.ndarray, y: np.ndarray) -> "Classifier": ...

    def predict(self, X: np.ndarray) -> np.ndarray: ...

    def get_params(self, deep: bool = True) -> dict[str, Any]: ...


class Predictor(Protocol):
    """What a search strategy needs from a learned model (``AffordanceModel`` is one).

    ``predict_action`` takes a batch of entities (``B x F``) and returns the predicted
    effect ids (``B``) and the predicted effect vectors (``B x F``, the prototypes,
    zero outside the action's relevant effect features).

    A predictor may also offer the methods of :class:`CompactablePredictor`; the planners then
    search on compact states (:mod:`affexp.planning.states`). Without them they search on
    full vectors, as before.
    """

    actions: tuple[str, ...]

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class CompactablePredictor(Protocol):
    """The optional Predictor methods that let a search carry only the features it reads.

    ``reads(action)``: the sorted feature indices ``predict_action(action, ...)`` depends on
    (ids and effects alike; None: unknown). ``writes(action)``: the sorted feature indices
    where its predicted effect can be non-zero. ``compact(index)``: a Predictor for entity
    vectors holding only the sorted features ``index`` (a superset of every ``reads``), which
    reads and writes only those columns and returns the same ids and, on those columns, the
    same effects as ``predict_action`` on full vectors; None, or no such method, and the
    planner places compact vectors into full ones for each call instead.
    """

    def reads(self, action: str) -> np.ndarray | None: ...

    def writes(self, action: str) -> np.ndarray | None: ...

    def compact(self, index: np.ndarray) -> Predictor | None: ...


@runtime_checkable
class SearchStrategy(Protocol):
    """Finds an action sequence whose predicted outcome satisfies a goal."""

    def plan(self, model: Predictor, entity: np.ndarray, goal: "Goal",
             recorder: "Recorder | None" = None) -> Plan: ...
