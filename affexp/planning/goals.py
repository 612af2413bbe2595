"""Goals: what a plan must achieve, in the three forms of thesis section 7.1.

A goal is a conjunction of *terms* plus, optionally, an *effect id*:

* ``effect`` terms constrain the **total effect** of the plan (the sum of the predicted
  effect prototypes, i.e. predicted final entity minus the start entity): "advance 1.2 m".
* ``entity`` terms constrain the **predicted final entity** (final feature values):
  "something close in the lower-middle cells".
* ``effect_id`` asks that the **last step** be a given action predicted to create a given
  effect class: ``{action: lift, id: 3}``.

Algorithm 1 tests "S = S_goal or Effect = E_goal" because a thesis goal is written in one
form only; a goal written with several forms here needs all of them.

A term names a feature or a pattern of the layout (``encoder.translation``,
``scan.mean[19:23,13:17]``) and either a ``target`` with a ``tolerance`` (default: 5 % of
the feature's maximum change, the thesis' choice: 8 cm for translation, 2.25 deg for
rotation) or ``min``/``max`` bounds. A pattern that selects several features needs
``reduce``, which says what is compared with the bounds:

* ``all``  - every selected feature on its own (each must be within the bounds),
* ``mean`` - their mean ("the block of cells is close on average"),
* ``min``/``max`` - their smallest/largest value ("some cell is closer than ...").

Each term also has a *scale* (its tolerance, or 5 % of the maximum change for bounds;
with ``mean``/``min``/``max`` the maximum change is the selected features' mean), which
turns feature units into comparable numbers: ``distance`` and ``error`` are sums over
terms of deviations measured in scales.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.files import plain_config
from affexp.features.layout import FeatureLayout
from affexp.planning.bounds import StepBounds

#: Fraction of a feature's maximum change used as the default tolerance (thesis 7.3.1).
DEFAULT_TOLERANCE = 0.05
REDUCTIONS: tuple[str, ...] = ("all", "mean", "min", "max")
_TERM_KEYS = ("feature", "target", "tolerance", "min", "max", "reduce")
_GOAL_KEYS = ("name", "description", "effect", "entity", "effect_id", "success")
# Ceil of a step count, forgiving rounding (2.0000000001 steps is 2 steps).
_STEP_EPS = 1e-9


@dataclass(frozen=True)
class Term:
    """One condition on a feature or a pattern of features (see the module docstring)."""

    feature: str
    target: float | None = None
    tolerance: float | None = None
    min: float | None = None
    max: float | None = None
    reduce: str | None = None

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], where: str = "goal term") -> "Term":
        if not isinstance(cfg, Mapping):
            raise ConfigError(f"{where} must be a mapping like {{feature: ..., target: ...}}, got {cfg!r}")
        extra = sorted(set(cfg) - set(_TERM_KEYS))
        if extra:
            raise ConfigError(f"{where} has unknown key(s) {extra}; known: {list(_TERM_KEYS)}")
        if "feature" not in cfg:
            raise ConfigError(f"{where} needs a 'feature' (a feature name or pattern)")

        def num(key: str) -> float | None:
            v = cfg.get(key)
            if v is None:
                return None
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ConfigError(f"{where} {key!r} must be a number, got {v!r}") from None
            if not math.isfinite(f):
                raise ConfigError(f"{where} {key!r} must be finite, got {v!r}")
            return f

        reduce = cfg.get("reduce")
        return cls(str(cfg["feature"]), num("target"), num("tolerance"), num("min"), num("max"),
                   None if reduce is None else str(reduce))


@dataclass(frozen=True)
class EffectId:
    """The last step must be ``action`` with predicted effect class ``id``."""

    action: str
    id: int

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any]) -> "EffectId":
        if not isinstance(cfg, Mapping) or set(cfg) != {"action", "id"}:
            raise ConfigError(f"goal effect_id must be {{action: <action>, id: <int>}}, got {cfg!r}")
        try:
            ident = int(cfg["id"])
        except (TypeError, ValueError):
            raise ConfigError(f"goal effect_id.id must be an integer, got {cfg['id']!r}") from None
        if ident < 0 or ident != cfg["id"]:
            raise ConfigError(f"goal effect_id.id must be a non-negative integer, got {cfg['id']!r}")
        return cls(str(cfg["action"]), ident)


@dataclass(frozen=True)
class _Band:
    """A compiled term: ``lo <= value <= hi`` with ``value`` of shape ``(B, m)``."""

    label: str
    index: np.ndarray      # (k,) feature indices into the full vector
    reduce: str
    lo: np.ndarray         # (m,), m = k for 'all', else 1
    hi: np.ndarray
    centre: np.ndarray | None
    scale: np.ndarray

    def values(self, x: np.ndarray, index: np.ndarray) -> np.ndarray:
        v = x[:, index]
        if self.reduce == "all":
            return v
        return getattr(v, self.reduce)(axis=1, keepdims=True)

    def violation(self, v: np.ndarray) -> np.ndarray:
        """How far outside the band, in scales; 0 inside. ``(B,)``."""
        over = np.maximum(np.maximum(self.lo - v, v - self.hi), 0.0) / self.scale
        return over.max(axis=1)

    def offset(self, v: np.ndarray) -> np.ndarray:
        """Distance from the target (or the band, for bounds), in scales. ``(B,)``."""
        if self.centre is None:
            return self.violation(v)
        return (np.abs(v - self.centre) / self.scale).max(axis=1)

    def steps(self, v: np.ndarray, bounds: StepBounds) -> np.ndarray:
        """Lower bound on the actions needed to enter the band, given one action's bounds."""
        low, high = bounds.low[self.index], bounds.high[self.index]
        if self.reduce == "mean":
            low, high = low.mean(keepdims=True), high.mean(keepdims=True)
        elif self.reduce in ("min", "max"):
            low, high = low.min(keepdims=True), high.max(keepdims=True)
        up = self.lo - v
        down = v - self.hi
        with np.errstate(divide="ignore", invalid="ignore"):
            need_up = np.where(high > 0, up / high, np.inf)
            need_down = np.where(low < 0, down / -low, np.inf)
        steps = np.where(up > 0, need_up, np.where(down > 0, need_down, 0.0))
        return np.ceil(steps - _STEP_EPS).max(axis=1)


class Goal:
    """A conjunction of effect terms, entity terms and an optional effect id.

    Every method is vectorised over a batch of ``B`` search nodes: ``entities`` is the
    predicted entity ``(B, F)``; ``effects`` is the accumulated effect, either full
    ``(B, F)`` or only the columns :attr:`effect_index` ``(B, len(effect_index))`` (what the
    search strategies keep, to save memory on large layouts); ``action`` and
    ``effect_ids`` ``(B,)`` describe the last step (``None`` at the start node).
    """

    def __init__(self, layout: FeatureLayout, *, effect: Sequence[Term] = (), entity: Sequence[Term] = (),
                 effect_id: EffectId | None = None, name: str = "", description: str = "",
                 success: Mapping[str, Any] | None = None):
        if not effect and not entity and effect_id is None:
            raise ConfigError(f"goal {name or '(unnamed)'!r} is empty; give at least one effect or entity term "
                              f"or an effect_id")
        self.layout = layout
        self.name = name
        self.description = description
        self.success = dict(success or {})
        self.effect_terms = tuple(effect)
        self.entity_terms = tuple(entity)
        self.effect_id = effect_id
        self._effect = [_compile(t, layout, f"goal {name!r} effect term") for t in self.effect_terms]
        self._entity = [_compile(t, layout, f"goal {name!r} entity term") for t in self.entity_terms]
        #: Columns of the effect vector the goal looks at (sorted, unique).
        self.effect_index = np.unique(np.concatenate([b.index for b in self._effect])) if self._effect \
            else np.zeros(0, dtype=np.int64)
        self._compact = [np.searchsorted(self.effect_index, b.index) for b in self._effect]
        #: Features of the entity the goal looks at (sorted, unique).
        self.entity_index = np.unique(np.concatenate([b.index for b in self._entity])) if self._entity \
            else np.zeros(0, dtype=np.int64)
        # entity columns of each entity term, for full vectors or those of on_columns()
        self._entity_width = layout.n_features
        self._entity_cols = [b.index for b in self._entity]

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], layout: FeatureLayout) -> "Goal":
        """Build from a ``conf/goal/<name>.yaml`` node (a mapping or an OmegaConf node)."""
        cfg = plain_config(cfg)
        if not isinstance(cfg, Mapping):
            raise ConfigError(f"a goal config must be a mapping, got {cfg!r}")
        extra = sorted(set(cfg) - set(_GOAL_KEYS))
        if extra:
            raise ConfigError(f"goal has unknown key(s) {extra}; known: {list(_GOAL_KEYS)}")
        name = str(cfg.get("name") or "")

        def terms(kind: str) -> list[Term]:
            items = cfg.get(kind) or []
            if not isinstance(items, Sequence) or isinstance(items, (str, bytes)):
                raise ConfigError(f"goal {name!r} {kind} must be a list of terms, got {items!r}")
            return [Term.from_config(t, f"goal {name!r} {kind} term {i}") for i, t in enumerate(items)]

        eid = cfg.get("effect_id")
        return cls(layout, effect=terms("effect"), entity=terms("entity"),
                   effect_id=None if eid is None else EffectId.from_config(eid),
                   name=name, description=str(cfg.get("description") or ""), success=cfg.get("success"))

    # ------------------------------------------------------------ evaluation
    def _effect_columns(self, effects: np.ndarray) -> list[np.ndarray]:
        width = np.asarray(effects).shape[-1]
        if width == self.layout.n_features:
            return [b.index for b in self._effect]
        if width == self.effect_index.size:
            return self._compact
        raise ConfigError(f"goal {self.name!r}: effects have {width} columns; expected {self.layout.n_features} "
                          f"(full) or {self.effect_index.size} (goal.effect_index)")

    def _entity_columns(self, entities: np.ndarray) -> list[np.ndarray]:
        width = np.asarray(entities).shape[-1]
        if width == self._entity_width:
            return self._entity_cols
        if width == self.layout.n_features:
            return [b.index for b in self._entity]
        raise ConfigError(f"goal {self.name!r}: entities have {width} columns; expected {self.layout.n_features} "
                          f"(full) or {self._entity_width} (the goal's on_columns index)")

    def _bands(self, entities: np.ndarray, effects: np.ndarray) -> list[tuple[_Band, np.ndarray]]:
        entities = np.atleast_2d(entities)
        effects = np.atleast_2d(effects)
        out = [(b, b.values(effects, cols)) for b, cols in zip(self._effect, self._effect_columns(effects))]
        out += [(b, b.values(entities, cols)) for b, cols in zip(self._entity, self._entity_columns(entities))]
        return out

    def on_columns(self, index: np.ndarray) -> "Goal":
        """The same goal for entity vectors holding only the sorted features ``index``
        (which must include :attr:`entity_index`); effects stay as described above."""
        index = np.asarray(index, dtype=np.int64)
        cols = [np.searchsorted(index, b.index) for b in self._entity]
        if any(c.size and (c.max() >= index.size or np.any(index[c] != b.index)) for c, b in zip(cols, self._entity)):
            raise ConfigError(f"goal {self.name!r}: the column index lacks features of its entity terms")
        out = copy.copy(self)
        out._entity_width, out._entity_cols = int(index.size), cols
        return out

    def id_matches(self, n: int, action: str | None, effect_ids: np.ndarray | None) -> np.ndarray:
        """``(n,)`` bool: the effect id the goal asks for (if any) is the one predicted for ``action``."""
        if self.effect_id is None:
            return np.ones(n, dtype=bool)
        if action != self.effect_id.action or effect_ids is None:
            return np.zeros(n, dtype=bool)
        return np.asarray(effect_ids).reshape(n) == self.effect_id.id

    def satisfied(self, entities: np.ndarray, effects: np.ndarray, action: str | None = None,
                  effect_ids: np.ndarray | None = None) -> np.ndarray:
        """``(B,)`` bool: every term holds (bounds inclusive) and the effect id matches."""
        n = np.atleast_2d(entities).shape[0]
        ok = self.id_matches(n, action, effect_ids)
        for band, v in self._bands(entities, effects):
            ok &= ((v >= band.lo) & (v <= band.hi)).all(axis=1)
        return ok

    def deviation(self, entities: np.ndarray, effects: np.ndarray, other_entities: np.ndarray,
                  other_effects: np.ndarray) -> np.ndarray:
        """``(B,)`` how far apart two states are *in what the goal measures*: the largest
        difference of any term's value between ``(entities, effects)`` and ``(other_entities,
        other_effects)``, in that term's scale (its tolerance, or 5 % of the maximum change
        for bounds). Below 1 the goal cannot tell the two apart."""
        mine, theirs = self._bands(entities, effects), self._bands(other_entities, other_effects)
        out = np.zeros(np.atleast_2d(entities).shape[0])
        for (band, v), (_, w) in zip(mine, theirs):
            out = np.maximum(out, (np.abs(v - w) / band.scale).max(axis=1))
        return out

    def distance(self, entities: np.ndarray, effects: np.ndarray, action: str | None = None,
                 effect_ids: np.ndarray | None = None) -> np.ndarray:
        """``(B,)`` how far from satisfied: the sum over terms of the violation in scales
        (+1 for an unmatched effect id); 0 exactly when :meth:`satisfied`.

        It is continuous and cheap, so it colours the search tree and reports how close a
        failed search came. It is not a step count; :meth:`steps_needed` is the heuristic.
        """
        n = np.atleast_2d(entities).shape[0]
        d = (~self.id_matches(n, action, effect_ids)).astype(np.float64)
        for band, v in self._bands(entities, effects):
            d += band.violation(v)
        return d

    def error(self, entities: np.ndarray, effects: np.ndarray, action: str | None = None,
              effect_ids: np.ndarray | None = None) -> np.ndarray:
        """``(B,)`` distance to the targets: the sum over terms of ``|value - target|`` in
        scales (bounds terms count their violation). Among plans of equal length the one
        with the smallest error is the best (thesis 7.3.2); it is the plan's ``goal_distance``.
        """
        n = np.atleast_2d(entities).shape[0]
        e = (~self.id_matches(n, action, effect_ids)).astype(np.float64)
        for band, v in self._bands(entities, effects):
            e += band.offset(v)
        return e

    def steps_needed(self, entities: np.ndarray, effects: np.ndarray, bounds: StepBounds,
                     action: str | None = None, effect_ids: np.ndarray | None = None) -> np.ndarray:
        """``(B,)`` lower bound on the number of further actions: 0 when satisfied, else
        at least 1, ``inf`` when no sequence of effects within ``bounds`` can get there.

        Guarantee: if every effect the model can predict lies within ``bounds`` (feature by
        feature), this never overestimates (admissible) and drops by at most one per action
        (consistent), so A* with it returns a shallowest plan. A term on a mean moves by at
        most the mean of the bounds per step, a min/max by at most the widest bound.
        """
        sat = self.satisfied(entities, effects, action, effect_ids)
        steps = np.zeros(sat.shape[0])
        for band, v in self._bands(entities, effects):
            steps = np.maximum(steps, band.steps(v, bounds))
        return np.where(sat, 0.0, np.maximum(steps, 1.0))

    # ------------------------------------------------------------ reporting
    def features(self) -> list[str]:
        """The feature names or patterns the goal mentions, effect terms first."""
        return [t.feature for t in self.effect_terms + self.entity_terms]

    def to_dict(self) -> dict[str, Any]:
        def term(t: Term) -> dict[str, Any]:
            return {k: getattr(t, k) for k in _TERM_KEYS if getattr(t, k) is not None}

        return {
            "name": self.name,
            "description": self.description,
            "effect": [term(t) for t in self.effect_terms],
            "entity": [term(t) for t in self.entity_terms],
            "effect_id": None if self.effect_id is None else {"action": self.effect_id.action, "id": self.effect_id.id},
        }

    def __repr__(self) -> str:
        return (f"Goal({self.name!r}, effect={self.features()[:len(self.effect_terms)]}, "
                f"entity={self.features()[len(self.effect_terms):]}, effect_id={self.effect_id})")


def _compile(term: Term, layout: FeatureLayout, where: str) -> _Band:
    label = f"{where} {term.feature!r}"
    index = layout.indices(term.feature)
    reduce = term.reduce
    if reduce is None:
        if index.size > 1:
            raise ConfigError(f"{label} selects {index.size} features; say how to combine them with "
                              f"reduce: {'|'.join(REDUCTIONS)}")
        reduce = "all"
    if reduce not in REDUCTIONS:
        raise ConfigError(f"{label} has reduce {reduce!r}; use one of {', '.join(REDUCTIONS)}")
    bounded = term.min is not None or term.max is not None
    if term.target is not None and bounded:
        raise ConfigError(f"{label}: give either target (with an optional tolerance) or min/max, not both")
    if term.target is None and not bounded:
        raise ConfigError(f"{label} needs a target or a min/max bound")
    if term.tolerance is not None and term.target is None:
        raise ConfigError(f"{label}: tolerance goes with target; with min/max the bounds are the tolerance")
    if term.tolerance is not None and not term.tolerance > 0:
        raise ConfigError(f"{label} has tolerance {term.tolerance}; it must be > 0")
    if term.min is not None and term.max is not None and term.min > term.max:
        raise ConfigError(f"{label} has min {term.min} > max {term.max}")

    max_change = layout.max_change[index]
    if reduce != "all":
        max_change = np.array([max_change.mean()])
    default = DEFAULT_TOLERANCE * max_change
    if term.target is not None:
        tol = default if term.tolerance is None else np.full_like(default, term.tolerance)
        centre = np.full_like(default, term.target)
        lo, hi, scale = centre - tol, centre + tol, tol
    else:
        centre = None
        lo = np.full_like(default, -np.inf if term.min is None else term.min)
        hi = np.full_like(default, np.inf if term.max is None else term.max)
        scale = default
    return _Band(label, index, reduce, lo, hi, centre, scale)
