"""Learned macro-behaviours: a frequently executed sequence becomes one more action.

Thesis 4.3: "a sequence of actions, which was at first derived through planning, may be
stored by the agent as a new behavior with its own entity and effect". Here a behaviour
that was executed often enough (``min_instances`` sequence instances) is learned from its
sequence instances *exactly as an atomic action* - the 2 %/2 % relevant effects, effect
classes by the configured clusterer, prototypes, ReliefF entity features and one classifier
(:func:`affexp.learning.fit.fit_action`) - and offered to the planner under the name
``macro:<behaviour>`` by :class:`MacroPredictor`, which wraps the atomic model. The search
strategies need no change: a macro is one action to them, so a plan through it is one step
shorter. Executing a plan expands each macro step into its atomic actions
(:meth:`MacroPredictor.expand`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from affexp.errors import ConfigError, DataError
from affexp.features.layout import FeatureLayout
from affexp.learning import persistence
from affexp.learning.compact import CompactPredictor
from affexp.learning.fit import fit_action
from affexp.learning.model import ActionModel
from affexp.learning.settings import LearnSettings
from affexp.protocols import Predictor
from affexp.sequences.naming import is_macro, macro_name, parse_behaviour


@dataclass(frozen=True)
class MacroSettings:
    """``planner.macro_learning`` values (see ``conf/experiment/macros.yaml``).

    ``min_instances``: a behaviour needs at least this many sequence instances to be learned;
    ``max_macros``: at most this many (the most frequent) are learned; ``min_length``: only
    sequences of at least this many actions (a one-action "sequence" is the atomic action);
    ``n_clusters``: the macro clusterer's cluster count (None: the clusterer config's own),
    lowered - as for atomic actions - to the number of instances.
    """

    min_instances: int = 10
    max_macros: int = 3
    min_length: int = 2
    n_clusters: int | None = None

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any] | None) -> "MacroSettings":
        d = dict(cfg or {})
        known = set(cls.__dataclass_fields__)
        extra = sorted(set(d) - known)
        if extra:
            raise ConfigError(f"unknown macro setting(s) {extra}; known: {sorted(known)}")
        out = cls(**d)
        for key in ("min_instances", "max_macros", "min_length"):
            v = getattr(out, key)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"macros.{key} must be a positive integer, got {v!r}")
        if out.n_clusters is not None and (not isinstance(out.n_clusters, int) or out.n_clusters < 1):
            raise ConfigError(f"macros.n_clusters must be null or a positive integer, got {out.n_clusters!r}")
        return out


def frequent_behaviours(behaviours: Sequence[str], settings: MacroSettings) -> list[str]:
    """The behaviours to learn: long enough, frequent enough, most frequent first (ties by
    name), at most ``max_macros``."""
    counts: dict[str, int] = {}
    for b in behaviours:
        counts[str(b)] = counts.get(str(b), 0) + 1
    ok = [b for b, n in counts.items()
          if n >= settings.min_instances and len(parse_behaviour(b)) >= settings.min_length]
    return sorted(ok, key=lambda b: (-counts[b], b))[: settings.max_macros]


@dataclass(frozen=True)
class Macro:
    """One learned sequence: ``name`` is ``macro:<behaviour>``, ``model`` the learned
    affordances of the whole sequence (its ``action`` is the behaviour name)."""

    name: str
    actions: tuple[str, ...]
    model: ActionModel
    report: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def from_model(cls, model: ActionModel, report: Mapping[str, Any] | None = None) -> "Macro":
        return cls(macro_name(model.action), parse_behaviour(model.action), model, dict(report or {}))


class MacroSet:
    """Macros learned over one feature layout; saved in the model file format."""

    def __init__(self, layout: FeatureLayout, macros: Sequence[Macro]):
        self.layout = layout
        self.macros: dict[str, Macro] = {m.name: m for m in macros}

    def __len__(self) -> int:
        return len(self.macros)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.macros)

    FILE_KIND = "macros"

    @cached_property
    def _encoded(self) -> persistence.Encoded:
        state = {"layout": self.layout.to_dict(), "macros": list(self.macros.values())}
        return persistence.encode(state, dataclass_types=(Macro, ActionModel))

    @cached_property
    def _content_hash(self) -> str:
        return self._encoded.hash

    @property
    def hash(self) -> str:
        return self._content_hash[:16]

    def save(self, path: str | Path) -> Path:
        return persistence.write(path, self._encoded, kind=self.FILE_KIND,
                                 header={"layout_fingerprint": self.layout.fingerprint, "macros": list(self.names)})

    @classmethod
    def load(cls, path: str | Path) -> "MacroSet":
        try:
            _, state, content_hash = persistence.read(path, kind=cls.FILE_KIND, dataclass_types=(Macro, ActionModel))
        except DataError as exc:
            if "not 'macros'" in str(exc):
                raise DataError(f"{path} is a model file but not a macro file; point planner.macros at "
                                f"macros.affexp") from None
            raise
        out = cls(FeatureLayout.from_dict(state["layout"]), state["macros"])
        out.__dict__["_content_hash"] = content_hash  # the hash is that of the file's content
        return out

    def metrics(self) -> dict[str, float]:
        """``count`` and, per macro, its learning figures keyed by the macro's letter code
        (``instances/FFF``; MLflow metric names cannot hold ``+``)."""
        from affexp.execution.report import plan_code

        out: dict[str, float] = {"count": float(len(self))}
        for m in self.macros.values():
            r = m.report
            for key in ("instances", "n_classes", "relevant_effect_features", "relevant_entity_features", "accuracy"):
                if isinstance(r.get(key), (int, float)):
                    out[f"{key}/{plan_code(m.actions)}"] = float(r[key])
        return out


def learn_macros(entities: np.ndarray, effects: np.ndarray, behaviours: np.ndarray, layout: FeatureLayout, *,
                 clusterer: Mapping[str, Any], classifier: Mapping[str, Any],
                 learn: Mapping[str, Any] | LearnSettings | None, macro_settings: MacroSettings, seed: int) -> MacroSet:
    """Learn a :class:`Macro` for every behaviour :func:`frequent_behaviours` picks from the
    sequence instances (``entities``/``effects`` ``N x F``, ``behaviours`` the ``N`` names;
    a sequence dataset's ``entities``, ``effects`` and ``actions``). Thresholds are the
    atomic learning's (``cfg.learn``)."""
    settings = learn if isinstance(learn, LearnSettings) else LearnSettings.from_mapping(learn)
    behaviours = np.asarray(behaviours).astype(str)
    clusterer = dict(clusterer)
    if macro_settings.n_clusters is not None:
        key = "n_components" if "n_components" in clusterer else "n_clusters"
        clusterer[key] = int(macro_settings.n_clusters)
    macros = []
    for b in frequent_behaviours(list(behaviours), macro_settings):
        rows = np.flatnonzero(behaviours == b)
        model, report = fit_action(entities, effects, rows, b, layout, clusterer=clusterer, classifier=classifier,
                                   settings=settings, seed=seed, timings={})
        macros.append(Macro.from_model(model, report))
    return MacroSet(layout, macros)


class MacroPredictor:
    """A :class:`~affexp.protocols.Predictor`: the atomic model's actions plus the macros.

    ``predict_action`` answers an atomic action with the wrapped model and a macro with
    the macro's own classifier and prototypes (zero outside its relevant effect features),
    so ``entity + effect`` estimates the entity after the whole sequence.
    """

    def __init__(self, model: Predictor, macros: MacroSet | Sequence[Macro]):
        self.model = model
        given = macros.macros.values() if isinstance(macros, MacroSet) else macros
        self.macros: dict[str, Macro] = {m.name: m for m in given}
        for name, m in self.macros.items():
            unknown = [a for a in m.actions if a not in model.actions]
            if unknown:
                raise ConfigError(f"macro {name} uses action(s) {unknown} the model does not have; "
                                  f"its actions are {list(model.actions)}")
        self.actions: tuple[str, ...] = tuple(model.actions) + tuple(self.macros)
        layout = getattr(model, "layout", None)
        if layout is not None and isinstance(macros, MacroSet) and macros.layout.fingerprint != layout.fingerprint:
            raise DataError("the macros were learned on a different feature layout than the model; "
                            "re-learn the macros for this model")

    # The wrapped model's identity, for the stages that check or log it.
    @property
    def layout(self) -> FeatureLayout:
        return self.model.layout  # type: ignore[attr-defined]

    @property
    def hash(self) -> str:
        base = str(getattr(self.model, "hash", ""))
        return base + "+" + "+".join(sorted(self.macros)) if self.macros else base

    def check_layout(self, layout: FeatureLayout) -> None:
        check = getattr(self.model, "check_layout", None)
        if check is not None:
            check(layout)

    def effect_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per feature, the least and greatest effect any action or macro can predict.

        The informed planners prune with these bounds; a macro does in one step what its
        actions do in several, so the atomic model's bounds alone would not be valid here.
        """
        base = getattr(self.model, "effect_bounds", None)
        if base is not None:
            low, high = (np.array(a, dtype=np.float64) for a in base())
        else:
            low, high = -self.layout.max_change.astype(np.float64), self.layout.max_change.astype(np.float64)
        for m in self.macros.values():
            p = np.asarray(m.model.prototypes, dtype=np.float64)
            if p.size:
                idx = m.model.relevant_effect
                low[idx] = np.minimum(low[idx], p.min(axis=0))
                high[idx] = np.maximum(high[idx], p.max(axis=0))
        np.minimum(low, 0.0, out=low)  # outside its relevant features a prediction is 0
        np.maximum(high, 0.0, out=high)
        return low, high

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if action not in self.macros:
            return self.model.predict_action(action, entities)
        m = self.macros[action].model
        e = np.asarray(entities)
        if e.ndim == 1:
            e = e[None, :]
        x = e[:, m.reads]
        ids = m.classify(x)
        dtype = e.dtype if np.issubdtype(e.dtype, np.floating) else np.float64
        effects = np.zeros(e.shape, dtype=dtype)
        effects[:, m.relevant_effect] = m.effect(ids, x)
        return ids, effects

    def predict_action_ranked(self, action: str, entities: np.ndarray,
                              ranks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The plan check's replays (:mod:`affexp.planning.plan_check`): an atomic action as
        the wrapped model replays it; a macro as its actions replayed one after the other
        (the effect ids are the macro's classifier's)."""
        ranked = getattr(self.model, "predict_action_ranked", None)
        if ranked is None:
            raise ConfigError("planner.min_agreement replays plans with the most similar training instances, "
                              "which this model cannot give; set planner.min_agreement=null")
        if action not in self.macros:
            return ranked(action, entities, ranks)
        start = np.atleast_2d(np.asarray(entities, dtype=np.float64))
        e = start.copy()
        for a in self.macros[action].actions:
            e = e + ranked(a, e, ranks)[1]
        m = self.macros[action].model
        return m.classify(start[:, m.reads]), e - start

    # Compact search states (the optional Predictor methods), when the wrapped model has them.
    def reads(self, action: str) -> np.ndarray | None:
        if action in self.macros:
            return self.macros[action].model.reads
        fn = getattr(self.model, "reads", None)
        return fn(action) if callable(fn) else None

    def writes(self, action: str) -> np.ndarray | None:
        if action in self.macros:
            return self.macros[action].model.relevant_effect
        fn = getattr(self.model, "writes", None)
        return fn(action) if callable(fn) else None

    def compact(self, index: np.ndarray) -> Predictor | None:
        """The atomic model's compact predictor plus the macros on the same columns
        (None when the wrapped model has no ``compact``)."""
        make = getattr(self.model, "compact", None)
        base = make(index) if callable(make) else None
        if base is None:
            return None
        macros = CompactPredictor({n: m.model for n, m in self.macros.items()}, index, self.layout.n_features)
        return _CompactMacros(base, macros, self.actions)

    def expand(self, actions: Sequence[str]) -> list[str]:
        """A plan's actions with every macro replaced by its atomic actions."""
        out: list[str] = []
        for a in actions:
            if is_macro(a):
                if a not in self.macros:
                    raise ConfigError(f"plan step {a} is no macro of this predictor; known: {list(self.macros)}")
                out.extend(self.macros[a].actions)
            else:
                out.append(a)
        return out

    def __repr__(self) -> str:
        return f"MacroPredictor({self.model!r}, macros={list(self.macros)})"


class _CompactMacros:
    """:meth:`MacroPredictor.compact`: atomic actions by the model's compact predictor,
    macros by their own."""

    def __init__(self, base: Predictor, macros: CompactPredictor, actions: tuple[str, ...]):
        self.base, self.macros, self.actions = base, macros, actions

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        which = self.macros if action in self.macros.actions else self.base
        return which.predict_action(action, entities)


#: Planner config keys that belong to the macros, not to the search strategy.
PLANNER_KEYS: tuple[str, ...] = ("macros",)


def planner_with_macros(model: Predictor, planner_cfg: Mapping[str, Any],
                        macros: MacroSet | Sequence[Macro] | None = None) -> tuple[Predictor, dict[str, Any]]:
    """``(predictor, search strategy config)`` for ``planner.macros``.

    ``planner.macros`` is ``false`` (plan with the atomic actions), a path to a
    ``macros.affexp`` file (plan with its macros too) or ``true`` (use the macros given
    here, or those of a model that is already a :class:`MacroPredictor`). The key is removed
    from the returned config, since no search strategy takes it.
    """
    cfg = dict(planner_cfg)
    setting = cfg.pop("macros", False)
    if macros is not None:
        return (model if isinstance(model, MacroPredictor) else MacroPredictor(model, macros)), cfg
    if setting is None or setting is False or isinstance(model, MacroPredictor):
        return model, cfg
    if setting is True:
        raise ConfigError("planner.macros=true needs learned macros; set planner.macros=<path to macros.affexp> "
                          "(written by experiment=macros) or planner.macros=false")
    if isinstance(setting, (str, Path)):
        return MacroPredictor(model, MacroSet.load(Path(setting).expanduser())), cfg
    raise ConfigError(f"planner.macros must be false, true or a path to macros.affexp, got {setting!r}")
