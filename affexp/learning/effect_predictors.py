"""Effect predictors: what an action will change, given the entity and its predicted effect class.

The thesis predicts the effect of an action on an entity as the *prototype* of the effect
class the classifier names (the class mean, or the member closest to it; 6.2.2, 7.2). Its
own section 7.7 names the flaw: "averaging over clusters to obtain the prototype reduces
the intensity of the prototype" and mixes up effects the goals tell apart. Measured on
held-out instances of the thesis-size DART data, a mean prototype predicts 34-79 % of the
real change of the goal cells even when the class is right.

A predictor is a scikit-learn style estimator (parameters stored by ``__init__``, learned
state ending in ``_``, ``fit`` returning ``self``) selected by name (``effect_predictor=...``):

* ``prototype`` - the thesis: the class prototype, whatever the entity.
* ``neighbors`` - the effect of the training instances most similar to the given entity
  (:class:`NeighborEffects`): a real effect of a situation like this one, at full intensity.

``input_features(relevant_entity, relevant_effect, layout)``: the sorted feature indices the
predictor reads (a function of its parameters). ``fit(X, effects, labels, prototypes, *,
relevant_entity, relevant_effect, layout)``: ``X`` holds the training entities on those
features, ``effects`` their effects on the ``relevant_effect`` features, ``labels`` their
effect ids, ``prototypes`` the ``K x d`` class prototypes; ``inputs_`` is then the features
read. ``predict(X, ids)`` takes entities on ``inputs_`` and returns ``B x d`` effects. ``bounds_`` is ``(low, high)``, the
elementwise extremes of every effect ``predict`` can return (informed planners prune with them).
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from scipy import sparse
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

from affexp.errors import ConfigError

#: Entities compared at once in the neighbour search (B x n distances per block).
_BLOCK = 1024
#: Each fitted neighbour predictor's standardised training inputs in float64, made once per
#: process rather than at every query (the model keeps and saves them as float32, half the
#: size; the distances are computed in float64 so that near-ties rank the same everywhere).
#: A thesis-size action is 1 000 x 1 500 values: 12 MB here.
_TRAIN64: "weakref.WeakKeyDictionary[Any, tuple[np.ndarray, np.ndarray]]" = weakref.WeakKeyDictionary()
#: Feature kinds that say *where* things are (``space: effect``): the grid's distances.
DISTANCE_KINDS: tuple[str, ...] = ("scan.min", "scan.max", "scan.mean")
SPACES: tuple[str, ...] = ("entity", "effect", "obstacles")
#: The feature kind ``space: obstacles`` reads: each cell's closest return.
OBSTACLE_KIND = "scan.min"
MODES: tuple[str, ...] = ("delta", "target")


def _bounds(effects: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if len(effects):
        return np.asarray(effects.min(axis=0), dtype=np.float64), np.asarray(effects.max(axis=0), dtype=np.float64)
    return np.zeros(effects.shape[1]), np.zeros(effects.shape[1])


class PrototypeEffects(BaseEstimator):
    """``effect_predictor=prototype``: the predicted class' prototype (thesis 7.2); reads no feature."""

    def input_features(self, relevant_entity: np.ndarray, relevant_effect: np.ndarray, layout: Any) -> np.ndarray:
        return np.zeros(0, dtype=np.int64)

    def fit(self, X: np.ndarray, effects: np.ndarray, labels: np.ndarray, prototypes: np.ndarray,
            **context: Any) -> "PrototypeEffects":
        self.prototypes_ = np.asarray(prototypes, dtype=np.float64)
        self.inputs_ = np.zeros(0, dtype=np.int64)
        self.bounds_ = _bounds(self.prototypes_)
        return self

    def predict(self, X: np.ndarray, ids: np.ndarray) -> np.ndarray:
        check_is_fitted(self, "prototypes_")
        return self.prototypes_[np.asarray(ids, dtype=np.int64)]


class NeighborEffects(BaseEstimator):
    """``effect_predictor=neighbors``: the effect of the nearest training instances.

    ``n_neighbors``: how many instances are averaged (1: the single most similar situation,
    at full intensity). ``within_class``: search only the instances of the predicted effect
    class (the classifier decides *what kind* of effect, the neighbours *how much* and
    *where*); False searches all of the action's instances. ``weights``: ``uniform`` or
    ``distance`` (inverse-distance weighted mean).

    ``space``: what "similar" means. ``entity``: Euclidean over the classifier's inputs (the
    ReliefF-selected relevant entity features), standardised; ``effect``: over the entity's
    distance features (``scan.min/max/mean``) and sensor readings *in the region the action
    changes* (its relevant effect features), standardised - where things are, there, is what
    decides what the action does to them. Features constant in training are ignored.
    ``obstacles``: over every cell's closest return (``scan.min``), in metres, as *how much
    closer than usual* it is (the cell's training median minus the value, floored at 0), so
    that the floor and the empty background count for nothing and two views are alike when
    things stand at the same places; and over the other sensors (encoders, crane),
    standardised, since a box hanging from the magnet turns with the robot where one on the
    floor does not. Measured on the development set's approach scenes
    whose witness starts with a turn (seed 0): of the turn's five nearest training
    instances, 33 % (entity), 48 % (effect) and 55 % (obstacles, scan cells alone) had an
    object within 15 cm of the scene's; in the entity space an empty view was nearer than
    any such instance (the ReliefF features of turn-right hardly cover the cells beside the
    robot). But turns with a box on the crane then lose their plans (docs/science.md, "Why
    turns miss a box beside the robot"): it is an option, off.

    ``mode``: ``delta`` adds the neighbours' effects to the entity (``next = e + effect``,
    the thesis' form); ``target`` predicts the neighbours' *resulting* values in the region
    the action changes (``effect = neighbour before + neighbour effect - e`` there), so the
    predicted entity is one the robot has really seen, however the search got here.

    ``target_groups``: sensor groups (of the feature layout, e.g. ``crane``) predicted as in
    ``target`` mode even when ``mode`` is ``delta``. A rope's tension is a state, not a
    geometry: after a drop it is zero and after a lift the load's weight, whatever it was
    before; adding a neighbour's change instead predicts negative tensions after a lift
    and a drop of different boxes.

    ``group_weights``: sensor group -> weight of its squared standardised differences in the
    distance (groups left out weigh 1; the convention of ``learn.group_weights``). Among the
    1 500 ReliefF features a loaded crane is one standardised feature against ~1 500 scan
    features, so a box under an empty magnet can have a loaded-crane situation as its
    nearest neighbour (where lift does nothing); ``{crane: 100}`` makes the rope's tension
    decide first. Only features the distance reads are weighted (the crane must be among
    them, e.g. by ``learn.always_relevant``).

    ``space_features``: feature names or patterns (``scan.*[24:29,12:18]``, ``crane.tension``)
    the distance is measured on instead of ``space`` (read whether ReliefF kept them or not),
    for an action whose outcome one region decides: what a drop leaves under the magnet is
    what stood there before and whether a box hung from the crane. ``target_features``: the
    same, predicted as resulting values like ``target_groups`` (those among the relevant
    effect features): after a drop those cells read what the most similar drop ended with,
    however many drops or moves the search chained before it.

    ``null_is_zero``: when the classifier names the "nothing happened" class (``learn.null_effect``,
    passed to ``fit`` as ``null_class``), predict exactly no change rather than a neighbour's
    sensor noise, so that the planner's no-op pruning drops the step (a drop the classifier
    calls "nothing happens" is then never part of a plan). On the benchmark's development set
    it changed no plan: the repeated drops of the false stack plans are not called null.
    """

    #: Models saved before these two parameters existed load without them (skops restores the
    #: attributes that were saved); their defaults, here, are what such a model did.
    space_features: tuple[str, ...] = ()
    target_features: tuple[str, ...] = ()

    def __init__(self, n_neighbors: int = 1, within_class: bool = True, weights: str = "uniform",
                 space: str = "entity", mode: str = "delta", target_groups: tuple[str, ...] | list[str] = (),
                 null_is_zero: bool = True, group_weights: dict[str, float] | None = None,
                 space_features: tuple[str, ...] | list[str] = (), target_features: tuple[str, ...] | list[str] = ()):
        self.n_neighbors = n_neighbors
        self.within_class = within_class
        self.weights = weights
        self.space = space
        self.mode = mode
        self.target_groups = target_groups
        self.null_is_zero = null_is_zero
        self.group_weights = group_weights
        self.space_features = space_features
        self.target_features = target_features

    def _check(self) -> None:
        if isinstance(self.n_neighbors, bool) or not isinstance(self.n_neighbors, int) or self.n_neighbors < 1:
            raise ConfigError(f"effect_predictor neighbors: n_neighbors must be an integer >= 1, got {self.n_neighbors!r}")
        if self.weights not in ("uniform", "distance"):
            raise ConfigError(f"effect_predictor neighbors: weights must be uniform or distance, got {self.weights!r}")
        if isinstance(self.target_groups, str) or not all(isinstance(g, str) for g in self.target_groups):
            raise ConfigError(f"effect_predictor neighbors: target_groups must be a list of feature groups, "
                              f"got {self.target_groups!r}")
        for key in ("space_features", "target_features"):
            value = getattr(self, key)
            if isinstance(value, str) or not all(isinstance(p, str) for p in value):
                raise ConfigError(f"effect_predictor neighbors: {key} must be a list of feature names or patterns "
                                  f"(e.g. ['scan.mean[24:29,12:18]', crane.tension]), got {value!r}")
        if not isinstance(self.null_is_zero, bool):
            raise ConfigError(f"effect_predictor neighbors: null_is_zero must be true or false, got {self.null_is_zero!r}")
        if not isinstance(self.within_class, bool):
            raise ConfigError(f"effect_predictor neighbors: within_class must be true or false, got {self.within_class!r}")
        weights = self.group_weights or {}
        if not isinstance(weights, dict) or not all(isinstance(g, str) and isinstance(w, (int, float))
                                                    and not isinstance(w, bool) and w >= 0 for g, w in weights.items()):
            raise ConfigError(f"effect_predictor neighbors: group_weights must map sensor groups to weights >= 0, "
                              f"got {self.group_weights!r}")
        if self.space not in SPACES:
            raise ConfigError(f"effect_predictor neighbors: space must be one of {', '.join(SPACES)}, got {self.space!r}")
        if self.mode not in MODES:
            raise ConfigError(f"effect_predictor neighbors: mode must be one of {', '.join(MODES)}, got {self.mode!r}")

    def input_features(self, relevant_entity: np.ndarray, relevant_effect: np.ndarray, layout: Any) -> np.ndarray:
        """The sorted feature indices this predictor reads, given the action's relevant
        entity and effect features (a function of the parameters alone)."""
        space, current = self._columns(np.asarray(relevant_entity, dtype=np.int64),
                                       np.asarray(relevant_effect, dtype=np.int64), layout)
        return np.union1d(space, current).astype(np.int64)

    def _columns(self, relevant_entity: np.ndarray, relevant_effect: np.ndarray,
                 layout: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(space, current)``: the feature indices the distance is measured on, and those
        whose current values ``target`` mode needs (the relevant effect features, or none)."""
        self._check()
        if self._space() == "features":
            space = self._named(self.space_features, "space_features", layout)
        elif self.space == "entity":
            space = relevant_entity
        elif self.space == "obstacles":
            if layout is None:
                raise ConfigError("effect_predictor neighbors: space=obstacles needs the feature layout")
            if OBSTACLE_KIND not in {b.kind for b in layout.blocks}:
                raise ConfigError(f"effect_predictor neighbors: space=obstacles reads {OBSTACLE_KIND}, which the "
                                  f"feature layout does not have; use space=entity")
            sl = layout.slice(OBSTACLE_KIND)   # and the other sensors: a loaded crane turns its box along
            space = np.union1d(np.arange(sl.start, sl.stop), np.flatnonzero(~layout.group_mask("scanner")))
        else:
            if layout is None:
                raise ConfigError("effect_predictor neighbors: space=effect needs the feature layout")
            keep = ~layout.group_mask("scanner")[relevant_effect]
            for kind in DISTANCE_KINDS:
                if kind in {b.kind for b in layout.blocks}:
                    sl = layout.slice(kind)
                    keep |= (relevant_effect >= sl.start) & (relevant_effect < sl.stop)
            space = relevant_effect[keep]
        current = relevant_effect[self._targets(relevant_effect, layout)]
        return np.asarray(space, dtype=np.int64), np.asarray(current, dtype=np.int64)

    def _space(self) -> str:
        """What the distance reads: ``features`` (``space_features`` given) or ``space``."""
        return "features" if len(self.space_features) else self.space

    @staticmethod
    def _named(patterns: Any, key: str, layout: Any) -> np.ndarray:
        """Sorted indices of every feature the names or patterns select."""
        if layout is None:
            raise ConfigError(f"effect_predictor neighbors: {key} needs the feature layout")
        return np.unique(np.concatenate([layout.indices(p) for p in patterns])).astype(np.int64)

    def _group_factors(self, space: np.ndarray, layout: Any) -> np.ndarray:
        """Per distance column, the factor on its standardised value: sqrt of its group's weight."""
        factors = np.ones(space.size)
        if self.group_weights:
            if layout is None:
                raise ConfigError("effect_predictor neighbors: group_weights needs the feature layout")
            known = {b.group for b in layout.blocks}
            for g, w in self.group_weights.items():
                if g not in known:
                    raise ConfigError(f"effect_predictor neighbors: group_weights has {g!r}; the feature "
                                      f"groups are {', '.join(sorted(known))}")
                factors[layout.group_mask(g)[space]] = np.sqrt(float(w))
        return factors

    def _targets(self, relevant_effect: np.ndarray, layout: Any) -> np.ndarray:
        """Mask over the relevant effect features predicted as resulting values."""
        if self.mode == "target":
            return np.ones(relevant_effect.size, dtype=bool)
        mask = np.zeros(relevant_effect.size, dtype=bool)
        if len(self.target_groups):
            if layout is None:
                raise ConfigError("effect_predictor neighbors: target_groups needs the feature layout")
            known = {b.group for b in layout.blocks}
            for g in self.target_groups:
                if g not in known:
                    raise ConfigError(f"effect_predictor neighbors: target_groups has {g!r}; the feature "
                                      f"groups are {', '.join(sorted(known))}")
                mask |= layout.group_mask(g)[relevant_effect]
        if len(self.target_features):
            mask |= np.isin(relevant_effect, self._named(self.target_features, "target_features", layout))
        return mask

    def fit(self, X: np.ndarray, effects: np.ndarray, labels: np.ndarray, prototypes: np.ndarray | None = None, *,
            relevant_entity: np.ndarray | None = None, relevant_effect: np.ndarray | None = None,
            layout: Any = None, null_class: int | None = None) -> "NeighborEffects":
        """``X`` holds the training entities on :meth:`input_features` (in that order);
        without the feature indices (a plain call) X's columns are the space itself.
        ``null_class``: the id of the "nothing happened" class, if the classes have one."""
        self._check()
        X = np.asarray(X)
        effects = np.asarray(effects, dtype=np.float32)
        if relevant_entity is None:
            if self.mode == "target" or self.space != "entity" or len(self.target_groups) or self.group_weights \
                    or len(self.space_features) or len(self.target_features):
                raise ConfigError("effect_predictor neighbors: space=effect|obstacles, mode=target, target_groups, "
                                  "group_weights, space_features and target_features need the feature indices")
            relevant_entity, relevant_effect = np.arange(X.shape[1]), np.zeros(0, dtype=np.int64)
        space, current = self._columns(np.asarray(relevant_entity, dtype=np.int64),
                                       np.asarray(relevant_effect, dtype=np.int64), layout)
        self.inputs_ = np.union1d(space, current).astype(np.int64)
        if X.shape[1] != self.inputs_.size:
            raise ConfigError(f"effect_predictor neighbors: fit got {X.shape[1]} entity columns, it reads "
                              f"{self.inputs_.size} (input_features)")
        self.space_pos_ = np.searchsorted(self.inputs_, space)
        self.current_pos_ = np.searchsorted(self.inputs_, current)
        self.target_cols_ = np.flatnonzero(self._targets(np.asarray(relevant_effect, dtype=np.int64), layout))
        Z = X[:, self.space_pos_]
        self.mean_ = Z.mean(axis=0, dtype=np.float64) if len(Z) else np.zeros(Z.shape[1])
        std = Z.std(axis=0, dtype=np.float64) if len(Z) else np.ones(Z.shape[1])
        self.scale_ = np.where(std > 1e-12, 1.0 / np.where(std > 1e-12, std, 1.0), 0.0)
        # obstacles: the cells compared as "how much closer than the usual closest return", in metres
        self.closer_ = layout.group_mask("scanner")[space] if self._space() == "obstacles" \
            else np.zeros(Z.shape[1], dtype=bool)
        if len(Z) and self.closer_.any():
            self.mean_[self.closer_] = np.median(Z[:, self.closer_], axis=0)
        self.scale_[self.closer_] = 1.0
        self.scale_ *= self._group_factors(space, layout)
        self.train_ = np.empty(Z.shape, dtype=np.float32)
        for lo in range(0, len(Z), _BLOCK):   # block by block: no n x d float64 copy
            self.train_[lo:lo + _BLOCK] = self._embed(Z[lo:lo + _BLOCK])
        self.train_sq_ = np.einsum("ij,ij->i", self.train_, self.train_, dtype=np.float64)
        # What a neighbour's instance makes of the region the action changes: its effect
        # (delta), or its resulting values there (target). 85-94 % of the relevant effect
        # values are exactly zero at thesis size (cells where nothing moved); kept sparse.
        result = effects.copy() if self.target_cols_.size else effects
        if self.target_cols_.size:
            result[:, self.target_cols_] += X[:, self.current_pos_].astype(np.float32)
        del Z
        self.results_ = sparse.csr_matrix(result)
        self.labels_ = np.asarray(labels, dtype=np.int64)
        self.null_class_ = None if null_class is None or not self.null_is_zero else int(null_class)
        lo, hi = _bounds(effects)
        if self.target_cols_.size:   # any resulting value minus any value seen there before or after
            rlo, rhi = _bounds(result[:, self.target_cols_])
            xlo, xhi = _bounds(X[:, self.current_pos_])
            lo[self.target_cols_] = rlo - np.maximum(rhi, xhi)
            hi[self.target_cols_] = rhi - np.minimum(rlo, xlo)
        self.bounds_ = (lo, hi)
        return self

    def _embed(self, Z: np.ndarray) -> np.ndarray:
        """Entities on the distance's columns -> the vectors the Euclidean distance compares:
        standardised, or (``obstacles``) how much closer than the cell's median return."""
        out = (Z - self.mean_) * self.scale_
        closer = getattr(self, "closer_", None)
        if closer is not None and closer.any():
            out[:, closer] = np.maximum(self.mean_[closer] - Z[:, closer], 0.0) * self.scale_[closer]
        return out

    def neighbors(self, X: np.ndarray, ids: np.ndarray | None, k: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(indices, distances)`` (``B x k``) of each entity's nearest training instances
        (``X`` on :attr:`inputs_`), of its class ``ids`` when ``within_class`` (``ids`` None:
        among all instances); index -1 (distance inf) pads when the class has fewer than ``k``
        (default ``n_neighbors``)."""
        check_is_fitted(self, "train_")
        X = np.asarray(X, dtype=np.float64)[:, self.space_pos_]
        within = self.within_class and ids is not None
        ids = np.asarray(ids if ids is not None else np.zeros(len(X)), dtype=np.int64)
        k = min(int(self.n_neighbors if k is None else k), max(len(self.labels_), 1))
        out_i = np.full((len(X), k), -1, dtype=np.int64)
        out_d = np.full((len(X), k), np.inf)
        cached = _TRAIN64.get(self)
        if cached is None or cached[0] is not self.train_:   # first query, or fitted again
            cached = _TRAIN64[self] = (self.train_, self.train_.astype(np.float64))
        train = cached[1]
        for lo in range(0, len(X), _BLOCK):
            z = self._embed(X[lo:lo + _BLOCK])
            d2 = (z * z).sum(axis=1)[:, None] - 2.0 * (z @ train.T) + self.train_sq_[None, :]
            np.maximum(d2, 0.0, out=d2)
            if within:
                d2[self.labels_[None, :] != ids[lo:lo + _BLOCK, None]] = np.inf
            part = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < d2.shape[1] else \
                np.broadcast_to(np.arange(d2.shape[1]), (len(z), d2.shape[1])).copy()
            pd = np.take_along_axis(d2, part, axis=1)
            order = np.lexsort((part, pd), axis=1)  # nearest first, ties by training row
            part, pd = np.take_along_axis(part, order, axis=1), np.take_along_axis(pd, order, axis=1)
            part[~np.isfinite(pd)] = -1
            out_i[lo:lo + len(z)], out_d[lo:lo + len(z)] = part, np.sqrt(pd)
        return out_i, out_d

    def predict(self, X: np.ndarray, ids: np.ndarray) -> np.ndarray:
        idx, dist = self.neighbors(X, ids)
        valid = idx >= 0
        if self.weights == "distance":
            w = np.where(valid, 1.0 / np.maximum(dist, 1e-9), 0.0)
        else:
            w = valid.astype(np.float64)
        w /= np.maximum(w.sum(axis=1, keepdims=True), 1e-300)
        return self._effects(X, np.where(valid, idx, 0), w, np.asarray(ids, dtype=np.int64))

    def predict_ranked(self, X: np.ndarray, ranks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(labels, effects)``: for each entity, the effect of its ``ranks[i]``-th nearest
        training instance among *all* of the action's instances (0: the nearest), whatever
        the classifier would say, and that instance's effect class. Replaying a plan with
        rank 0, 1, ... asks how the plan would have gone in each of the most similar
        situations the robot has met (:mod:`affexp.planning.plan_check`)."""
        ranks = np.asarray(ranks, dtype=np.int64).reshape(-1)
        if len(ranks) != len(X) or (ranks < 0).any():
            raise ConfigError(f"predict_ranked needs one rank >= 0 per entity, got {ranks.tolist()} for {len(X)}")
        idx, _ = self.neighbors(X, None, k=int(ranks.max()) + 1 if len(ranks) else 1)
        rows = idx[np.arange(len(idx)), np.minimum(ranks, idx.shape[1] - 1)][:, None]
        labels = self.labels_[rows[:, 0]]
        return labels, self._effects(X, rows, np.ones(rows.shape), labels)

    def _effects(self, X: np.ndarray, rows: np.ndarray, w: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """The weighted effects of training ``rows`` (``B x k``) for entities ``X`` whose
        effect class is ``ids``."""
        out = np.zeros((len(rows), self.results_.shape[1]))
        for j in range(rows.shape[1]):       # k sparse row gathers, each B x d
            part = self.results_[rows[:, j]]
            out += w[:, j:j + 1] * (part.toarray() if sparse.issparse(part) else part)
        tcols = getattr(self, "target_cols_", None)
        if tcols is None and self.mode == "target":   # a model saved before target_groups
            tcols = np.arange(out.shape[1])
        if tcols is not None and tcols.size:
            out[:, tcols] -= np.asarray(X, dtype=np.float64)[:, self.current_pos_]
        if getattr(self, "null_class_", None) is not None:
            out[ids == self.null_class_] = 0.0
        return out
