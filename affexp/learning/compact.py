"""Predictions on compact entity vectors: only the features a search can ever read.

A search with the thesis model reads 1 500 entity features per action (the classifiers'
inputs) and a handful for the goal, out of 35 103. :class:`CompactPredictor` predicts for
entity vectors that hold only the sorted feature columns ``index`` (which must include
every action's relevant entity features) and returns effects on those columns alone; ids
and effect values are exactly those of the full prediction on the same features.
:meth:`AffordanceModel.compact <affexp.learning.model.AffordanceModel.compact>` builds one.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from affexp.errors import ConfigError

if TYPE_CHECKING:
    from affexp.learning.model import ActionModel


def check_index(index: np.ndarray, n_features: int) -> np.ndarray:
    """``index`` as sorted, unique int64 feature indices below ``n_features``."""
    idx = np.asarray(index, dtype=np.int64).reshape(-1)
    if idx.size and (np.any(np.diff(idx) <= 0) or idx[0] < 0 or idx[-1] >= n_features):
        raise ConfigError(f"a compact feature index must be sorted, unique and within 0..{n_features - 1}")
    return idx


def positions(index: np.ndarray, features: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(which, where)``: the positions in ``features`` of those ``index`` holds, and
    their positions in ``index``."""
    features = np.asarray(features, dtype=np.int64)
    if index.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    where = np.searchsorted(index, features)
    inside = (where < index.size) & (index[np.minimum(where, index.size - 1)] == features)
    return np.flatnonzero(inside), where[inside]


class CompactPredictor:
    """A :class:`~affexp.protocols.Predictor` over ``B x len(index)`` entity vectors.

    ``models`` maps each action to its :class:`~affexp.learning.model.ActionModel`
    (atomic actions and macros alike); ``index`` is the sorted full-vector feature index
    of each compact column. Effects outside ``index`` are not computed: a search that
    carries only these columns never reads them.
    """

    def __init__(self, models: Mapping[str, "ActionModel"], index: np.ndarray, n_features: int):
        self.index = check_index(index, n_features)
        self.n_features = int(n_features)
        self.actions: tuple[str, ...] = tuple(models)
        self._maps = {}
        for action, m in models.items():
            _, read_pos = positions(self.index, m.reads)
            if read_pos.size != np.asarray(m.reads).size:
                raise ConfigError(f"the compact feature index lacks {np.asarray(m.reads).size - read_pos.size} "
                                  f"feature(s) that action {action!r} reads; include model.reads({action!r})")
            columns, write_pos = positions(self.index, m.relevant_effect)
            self._maps[action] = (m, read_pos, columns, write_pos)

    def predict_action(self, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(ids (B,), effects (B, len(index)))`` for compact ``entities``."""
        try:
            m, read_pos, columns, write_pos = self._maps[action]
        except KeyError:
            raise ConfigError(f"the model has no action {action!r}; its actions are {list(self.actions)}") from None
        e = np.asarray(entities)
        if e.ndim == 1:
            e = e[None, :]
        if e.ndim != 2 or e.shape[1] != self.index.size:
            raise ConfigError(f"compact entities must be (B, {self.index.size}), got shape {np.shape(entities)}")
        x = e[:, read_pos]
        ids = m.classify(x)
        dtype = e.dtype if np.issubdtype(e.dtype, np.floating) else np.float64
        effects = np.zeros(e.shape, dtype=dtype)
        effects[:, write_pos] = m.effect(ids, x, columns)
        return ids, effects

    def __repr__(self) -> str:
        return f"CompactPredictor({len(self.actions)} actions, {self.index.size} of {self.n_features} features)"
