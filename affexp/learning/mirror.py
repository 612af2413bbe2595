"""``learn.mirror``: every relation instance also teaches its mirror image.

The robot and the physics are symmetric about the robot's heading (:mod:`affexp.features.mirror`),
so "turn-left here did this" is as much a fact as "turn-right in the mirrored scene did the
mirrored thing". Learning from both doubles an action's instances for no simulation: each
turn learns from the other turn's experience, and a scene whose object stands on the left
is covered by every instance that had it on the right. ``learn.mirror`` names the actions
whose instances are mirrored (true: all). ``method=affexp`` mirrors the turns and the
turn-then-move sequences only: with lift mirrored too, its classes and ReliefF features
changed and boxes right under the magnet lost their "lifted" neighbours (docs/science.md).
The thesis has no such step (its robot learns only from what it did); ``false`` keeps it so.

The mirrored instances are not stored: :class:`MirroredRows` puts them after the dataset's
rows (row ``N + i`` is the mirror of dataset row ``source[i]``) and reads them from the
dataset's rows on demand, through the same :func:`~affexp.data.matrix.read_block` every
learning step uses, so memory grows with what a step reads, as without the mirror.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from affexp.data.matrix import read_block
from affexp.errors import ConfigError
from affexp.features.layout import FeatureLayout
from affexp.features.mirror import mirror_map
from affexp.learning.settings import LearnSettings

#: The mirror of each of the thesis' actions; a sequence behaviour's is its steps' mirrors.
ACTION_MIRRORS: Mapping[str, str] = {"move-forward": "move-forward", "turn-left": "turn-right",
                                     "turn-right": "turn-left", "lift": "lift", "drop": "drop"}
#: How a sequence behaviour's name joins its steps (``turn-left+move-forward``).
SEQUENCE_JOIN = "+"


def mirror_action(action: str) -> str:
    """The mirror of an action or of a sequence behaviour (``a+b`` -> ``mirror(a)+mirror(b)``)."""
    steps = action.split(SEQUENCE_JOIN)
    unknown = [s for s in steps if s not in ACTION_MIRRORS]
    if unknown:
        raise ConfigError(f"learn.mirror: action {action!r} has no known mirror (none for {', '.join(unknown)}; "
                          f"known: {', '.join(ACTION_MIRRORS)}); list only those in learn.mirror, or set it false")
    return SEQUENCE_JOIN.join(ACTION_MIRRORS[s] for s in steps)


def mirrored_actions(setting: bool | Sequence[str], actions: Sequence[str]) -> list[str]:
    """The actions (of ``actions``, the dataset's) whose instances ``learn.mirror`` mirrors."""
    if setting is True:
        return list(actions)
    return [a for a in actions if a in set(setting or ())]


class MirroredRows:
    """An ``(N + M) x F`` float32 matrix: the ``N`` rows of ``base``, then the mirrors of
    ``base``'s rows ``source`` (``x[perm] * sign``, :func:`~affexp.features.mirror.mirror_map`).
    Holds no data; :meth:`block` reads what is asked from ``base``."""

    ndim = 2
    dtype = np.dtype(np.float32)

    def __init__(self, base: Any, source: np.ndarray, perm: np.ndarray, sign: np.ndarray):
        self.base = base
        self.source = np.asarray(source, dtype=np.int64)
        self.perm = np.asarray(perm, dtype=np.int64)
        self.sign = np.asarray(sign, dtype=np.float32)
        self.n_base = int(base.shape[0])
        self.shape = (self.n_base + len(self.source), int(base.shape[1]))

    def __len__(self) -> int:
        return self.shape[0]

    def block(self, rows: Any, cols: Any = None) -> np.ndarray:
        """``len(rows) x len(cols)`` float32 (``cols`` None: every column), in the order asked."""
        rows = np.arange(self.shape[0])[rows] if isinstance(rows, slice) else np.asarray(rows, dtype=np.int64)
        cols = np.arange(self.shape[1]) if cols is None else np.asarray(cols, dtype=np.int64)
        if rows.size and (rows.min() < 0 or rows.max() >= self.shape[0]):
            raise IndexError(f"row index out of range for {self.shape[0]} rows")
        out = np.empty((len(rows), len(cols)), dtype=np.float32)
        real = rows < self.n_base
        if real.any():
            out[real] = read_block(self.base, rows[real], cols)
        if (~real).any():
            out[~real] = read_block(self.base, self.source[rows[~real] - self.n_base], self.perm[cols]) * self.sign[cols]
        return out


def with_mirrors(entities: Any, effects: Any, actions: np.ndarray, layout: FeatureLayout,
                 setting: bool | Sequence[str]) -> tuple[Any, Any, np.ndarray, np.ndarray]:
    """``(entities, effects, actions, mirrored)``: the instances of the actions ``learn.mirror``
    names, mirrored, appended (learned by the mirror action), and which rows are mirrors.
    All unchanged (no mirror) when it names none."""
    actions = np.asarray(actions).astype(str)
    chosen = mirrored_actions(setting, sorted(set(actions)))
    if not chosen:
        return entities, effects, actions, np.zeros(len(actions), dtype=bool)
    perm, sign = mirror_map(layout)
    names = {a: mirror_action(a) for a in chosen}
    source = np.flatnonzero(np.isin(actions, chosen)).astype(np.int64)
    extra = [names[a] for a in actions[source]]   # as objects first: "turn-right" outgrows a "<U9" array
    return (MirroredRows(entities, source, perm, sign), MirroredRows(effects, source, perm, sign),
            np.array([*actions.tolist(), *extra], dtype=str),
            np.concatenate([np.zeros(len(actions), dtype=bool), np.ones(len(source), dtype=bool)]))


def counting_mirrors(settings: LearnSettings, rows: np.ndarray, mirrored: np.ndarray) -> LearnSettings:
    """``settings`` for an action whose instances ``rows`` include mirrors.

    The class-size settings count the robot's own experiences: a mirror image is the same
    experience seen from the other side, not a new one, so ``min_class_size`` and
    ``instances_per_class`` grow with the share of mirrors. Unscaled, with every action
    mirrored, every class doubled, twice as many survived ``min_class_size``, and lift's
    "lifted" split into 7 classes of 24-39 instances (development set, seed 0)."""
    own = int((~mirrored[rows]).sum())
    factor = len(rows) / max(own, 1)
    if factor == 1:
        return settings
    return dataclasses.replace(settings, min_class_size=int(round(settings.min_class_size * factor)),
                               instances_per_class=None if settings.instances_per_class is None
                               else int(round(settings.instances_per_class * factor)))
