"""Search states: which features a node carries, which steps change nothing, which states merge.

**Compact states.** A node needs only the features the search can ever read: every
action's ``model.reads(action)`` (the classifiers' inputs) and the goal's features; the
effects written into them keep them up to date, effects elsewhere are never read. A
predictor that says what it reads (the optional ``reads``/``writes``/``compact`` methods
of :class:`~affexp.protocols.Predictor`) is searched on those columns alone - for the
thesis model 3 196 of 35 103 features, with the very same ids, effects and goal tests. A
predictor that does not say is searched on full vectors, as before.

**No-op pruning.** A step whose predicted effect is below ``noop_tolerance`` x the
feature's ``max_change`` on every feature it writes (of those the search carries) leaves
the state where it was: its node is goal-tested like any other but not expanded, since
its parent reaches everything it could, one step sooner. Judged on the effect vector, not
on a class label, so it holds whatever the effect predictor is.

**State merging.** Nodes whose states agree within ``merge_tolerance`` x ``max_change`` on
every carried feature (each value rounded to that grid; the same state reached by two
orders of the same steps) are one state: only the best of them is expanded - the
shallowest, then the smallest goal error, then Algorithm 1's queue order, as
:meth:`SearchTree.ranked` - so the best plan through any of them is still found. States
are compared by a 128-bit hash of their rounded values.

Both prunings are on by default and can be switched off (``prune_noops: false``,
``merge_states: false``, ``compact: false``) to run Algorithm 1 as written.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError, DataError
from affexp.learning.compact import check_index, positions
from affexp.planning.goals import Goal
from affexp.protocols import Predictor

# Fixed seed of the merge hash's multipliers: the same states give the same keys in every run.
_HASH_SEED = 20071
# Smallest non-zero merge tolerance: finer grids would overflow int64 for large features.
MIN_MERGE_TOLERANCE = 1e-12


def check_tolerance(value: Any, key: str, strategy: str, minimum: float = 0.0) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) \
            or value < 0 or (0 < value < minimum):
        extra = f" (0, or at least {minimum:g})" if minimum else ""
        raise ConfigError(f"planner {strategy!r} {key} must be a number >= 0{extra}, got {value!r}")


def check_flag(value: Any, key: str, strategy: str) -> None:
    if not isinstance(value, bool):
        raise ConfigError(f"planner {strategy!r} {key} must be true or false, got {value!r}")


def _feature_sets(model: Predictor, method: str) -> dict[str, np.ndarray] | None:
    fn = getattr(model, method, None)
    if not callable(fn):
        return None
    out = {}
    for a in model.actions:
        idx = fn(a)
        if idx is None:
            return None
        out[a] = np.asarray(idx, dtype=np.int64).reshape(-1)
    return out


class EmbeddedPredictor:
    """Compact states for a predictor that says what it reads but has no ``compact()``:
    each call places the compact columns into a full vector (zeros elsewhere, never read)."""

    def __init__(self, model: Predictor, index: np.ndarray, n_features: int):
        self.model, self.index, self.n_features = model, index, n_features
        self.actions = tuple(model.actions)

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        full = np.zeros((len(entities), self.n_features))
        full[:, self.index] = entities
        ids, eff = self.model.predict_action(action, full)
        eff = np.asarray(eff, dtype=np.float64)
        if eff.shape != full.shape:
            raise DataError(f"model.predict_action({action!r}) returned ids {np.shape(ids)} and effects {eff.shape} "
                            f"for {len(full)} entities; expected ({len(full)},) and {full.shape}")
        return ids, eff[:, self.index]


@dataclass
class SearchSpace:
    """The state vectors of one search and what the strategies do with them.

    ``model`` is what the search calls (compact or the original predictor), ``goal`` the
    goal over its states, ``index`` the full-vector feature of each state column (None:
    full vectors), ``effect_cols`` the state columns of ``goal.effect_index``, ``check``
    the plan check, if any.
    """

    model: Predictor
    goal: Goal
    index: np.ndarray | None
    effect_cols: np.ndarray
    written: dict[str, np.ndarray] | None
    noop_scale: np.ndarray | None
    merge_cell: np.ndarray | None
    hash_mult: np.ndarray | None = None
    #: Optional plan check (:class:`~affexp.planning.plan_check.NeighborRollouts`): a goal-
    #: satisfying child counts as a plan only if ``check.accept([its actions])``.
    check: Any = None
    #: Optional (``A + 1, A``) mask of steps skipped after the parent's last action (last row:
    #: the start): ``planner.prefer_sequences``, :mod:`affexp.planning.canonical`.
    redundant: np.ndarray | None = None
    #: ``planner.min_last_change`` for this goal (None: off): a goal-satisfying child counts
    #: only if it differs from its parent by that many of the goal's scales.
    min_last_change: float | None = None

    @property
    def checks_spent(self) -> bool:
        """The plan check's budget (``max_plans_checked``) is used up: no later plan can be accepted."""
        return self.check is not None and self.check.spent

    @classmethod
    def build(cls, model: Predictor, goal: Goal, *, compact: bool = True, noop_tolerance: float | None = 0.02,
              merge_tolerance: float | None = 1e-6) -> "SearchSpace":
        """``None`` tolerances switch that pruning off; ``compact=False`` keeps full vectors."""
        layout = goal.layout
        n = layout.n_features
        reads = _feature_sets(model, "reads") if compact else None
        writes = _feature_sets(model, "writes")
        index = None
        search_model: Predictor = model
        if reads is not None:
            index = check_index(np.unique(np.concatenate([*reads.values(), goal.entity_index, goal.effect_index,
                                                          np.zeros(0, dtype=np.int64)])), n)
            if index.size == n:
                index = None
            else:
                make = getattr(model, "compact", None)
                search_model = make(index) if callable(make) else None
                if search_model is None:
                    search_model = EmbeddedPredictor(model, index, n)
        cols = np.arange(n) if index is None else index
        effect_cols = np.searchsorted(cols, goal.effect_index)
        written = None if writes is None else {a: positions(cols, w)[1] for a, w in writes.items()}
        scale = layout.max_change[cols]
        return cls(
            model=search_model,
            goal=goal if index is None else goal.on_columns(index),
            index=index,
            effect_cols=effect_cols,
            written=written,
            noop_scale=None if noop_tolerance is None else noop_tolerance * scale,
            merge_cell=None if merge_tolerance is None else merge_tolerance * scale,
            hash_mult=None if merge_tolerance is None else _multipliers(cols.size),
        )

    @property
    def width(self) -> int:
        """Floats per state vector."""
        return int(self.goal.layout.n_features if self.index is None else self.index.size)

    def start(self, entity: np.ndarray) -> np.ndarray:
        """The start entity as a state vector ``(width,)``."""
        return entity if self.index is None else entity[self.index]

    def noop(self, action: str, effects: np.ndarray) -> np.ndarray:
        """``(B,)``: the step changed no carried feature by more than the no-op tolerance."""
        if self.noop_scale is None:
            return np.zeros(len(effects), dtype=bool)
        cols = None if self.written is None else self.written[action]
        if cols is None or 4 * cols.size > effects.shape[1]:   # elsewhere effects are 0: test them all
            return (np.abs(effects) <= self.noop_scale).all(axis=1)
        return (np.abs(effects[:, cols]) <= self.noop_scale[cols]).all(axis=1)

    @property
    def merging(self) -> bool:
        return self.merge_cell is not None

    def keys(self, states: np.ndarray) -> list[Hashable]:
        """One hashable key per state row: equal for states on the same merge grid point."""
        if self.merge_cell is None or self.hash_mult is None or len(states) == 0:
            return []
        if not np.any(self.merge_cell):      # tolerance 0: bit-identical states
            q = np.ascontiguousarray(states, dtype=np.float64).view(np.uint64)
        else:
            q = np.rint(states / self.merge_cell).astype(np.int64).view(np.uint64)
        h = q @ self.hash_mult               # wraps modulo 2**64: exact, independent of the batch
        return list(zip(h[:, 0].tolist(), h[:, 1].tolist()))

    def describe(self) -> dict[str, Any]:
        return {"state_features": self.width, "compact": self.index is not None,
                "prune_noops": self.noop_scale is not None, "merge_states": self.merging,
                **({"plan_check": self.check.describe()} if self.check is not None else {})}


def _multipliers(width: int) -> np.ndarray:
    """``(width, 2)`` odd 64-bit multipliers of the state hash, the same in every run."""
    rng = np.random.default_rng(_HASH_SEED)
    return rng.integers(0, 2 ** 63, size=(width, 2), dtype=np.uint64) * np.uint64(2) + np.uint64(1)
