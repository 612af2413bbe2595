"""Steps the search skips because a twin plan predicts the same moves better
(``planner.prefer_sequences``, ``planner.skip_reversals``).

With sequence behaviours (:mod:`affexp.simulators.behaviours`) the same moves can be
planned in several ways: ``move-forward move-forward`` or ``move-forward+move-forward``;
``turn-left move-forward`` or ``turn-left+move-forward``; three moves as
``move-forward move-forward+move-forward`` or ``move-forward+move-forward move-forward``.
Their predictions are not equally good: a step is predicted from the entity it starts in,
and only the first step starts in a real one. A learned sequence taken first predicts its
moves from the real entity; the same moves split so that the sequence comes second predict
it from a predicted entity, which drifts off the data - on the development set (seed 2027),
``move-forward move-forward+move-forward`` drove into the box ahead in 5 of the 12 advance
scenes that missed. Measured there, skipping that shape made the search find worse plans
instead (right decisions 70.0 -> 68.5 %), so preferring *every* sequence is not the
default; ``method=affexp`` prefers only ``move-forward+move-forward`` (below).

With ``prefer_sequences`` the search skips a step whose first atomic action, together with
the atomic action before it, is one of the model's sequence behaviours: that plan has a twin
in which the sequence starts one step earlier (``move-forward move-forward`` ->
``move-forward+move-forward``; ``move-forward move-forward+move-forward`` ->
``move-forward+move-forward move-forward``; ``turn-left move-forward`` ->
``turn-left+move-forward``). Only atomic steps are joined; macros
(``macro:...``, :mod:`affexp.sequences`) are left alone. ``prefer_sequences`` may also list
the sequences to prefer: with ``[move-forward+move-forward]`` the development set's advance
misses of that shape got detours (advance 82 -> 90 % with ``skip_reversals``), while
``turn-left move-forward`` stays plannable - its chained prediction reached approach goals
that the learned ``turn-left+move-forward`` was not predicted to reach (all sequences
preferred: approach 58 -> 52 %).

With ``skip_reversals`` the search skips a step that starts by undoing the atomic step
before it: two atomic actions whose mean effects on the encoders cancel, as the robot
learned them (``turn-left`` then ``turn-right``, or ``turn-right+move-forward``). A
sequence step counts by its last atomic action (``turn-left+turn-left`` then
``turn-right``: the twin is ``turn-left``). The robot is then back where it was, and the
twin plan without the pair plans from the entity it really sees there; through the pair,
the plan is predicted from a predicted view in which whatever left the scanner's field of
view with the first turn is gone. On the development set this was how plans drove into
the box ahead (``turn-left turn-right+move-forward move-forward+move-forward``: 4 of the 12
advance plans that missed, 12 of 14 with ``prefer_sequences``) and dropped loads onto
spheres (``turn-left turn-right drop``).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Any

import numpy as np

from affexp.features.layout import FeatureLayout
from affexp.sequences.naming import SEPARATOR, is_macro, parse_behaviour


def _atomic(name: str) -> bool:
    return not is_macro(name) and len(parse_behaviour(name)) == 1


def reversals(model: Any, layout: FeatureLayout, tolerance: float) -> frozenset[tuple[str, str]]:
    """Pairs ``(p, q)`` of atomic actions that each move the robot and whose mean effects on
    the encoder features cancel within ``tolerance`` x each feature's ``max_change`` (from
    the model's ``mean_effect(action)``; a model without it has none)."""
    mean = getattr(model, "mean_effect", None)
    if not callable(mean):
        return frozenset()
    enc = layout.group_mask("encoders")
    scale = layout.max_change[enc]
    moves = {}
    for a in model.actions:
        if _atomic(str(a)):
            m = np.asarray(mean(a), dtype=np.float64)[enc] / scale
            if np.abs(m).max(initial=0.0) > tolerance:
                moves[str(a)] = m
    return frozenset((p, q) for p in moves for q in moves
                     if np.abs(moves[p] + moves[q]).max(initial=0.0) <= tolerance)


def preferred_sequences(actions: Sequence[str], sequences: bool | Collection[str]) -> set[str]:
    """The sequence behaviours among ``actions`` that ``prefer_sequences`` asks for: all of
    them (True), none (False) or the listed ones. A listed sequence the model has not learned
    is left out - there is no twin plan to prefer - so ``method=affexp`` with
    ``collect.sampler.sequences=[]`` plans as before."""
    names = [str(a) for a in actions]
    learned = {a for a in names if not is_macro(a) and not _atomic(a)}
    if isinstance(sequences, bool):
        return learned if sequences else set()
    return {str(s) for s in sequences} & learned


def redundant_steps(actions: Sequence[str], sequences: bool | Collection[str] = True,
                    undo: frozenset[tuple[str, str]] = frozenset()) -> np.ndarray | None:
    """``(A + 1, A)`` bools: ``[p, a]`` is true when a step ``actions[a]`` after a step
    ``actions[p]`` has a twin plan that predicts better - with ``sequences`` (True: every
    sequence behaviour, or a list of them), one that takes a sequence behaviour one step
    earlier (only after an atomic step); with ``undo`` (pairs from :func:`reversals`), the
    plan without the pair, the last atomic action of ``actions[p]`` against the first of
    ``actions[a]`` (the twin is always plannable in atomic actions). The
    last row is the start node (nothing before it). None when nothing is skipped."""
    names = [str(a) for a in actions]
    learned = preferred_sequences(names, sequences)
    if not learned and not undo:
        return None
    out = np.zeros((len(names) + 1, len(names)), dtype=bool)
    for p, before in enumerate(names):
        if is_macro(before):
            continue
        last = parse_behaviour(before)[-1]
        for a, step in enumerate(names):
            if is_macro(step):
                continue
            first = parse_behaviour(step)[0]
            joins = _atomic(before) and f"{before}{SEPARATOR}{first}" in learned
            out[p, a] = joins or (last, first) in undo
    return out if out.any() else None
