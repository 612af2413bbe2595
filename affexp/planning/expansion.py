"""What every search strategy shares: checked inputs, batched expansion, the final Plan.

Expansion follows Algorithm 1 lines 12-18 for a whole batch of nodes at once: for each
action, one model call predicts the effect of that action on every node of the batch;
next entity = entity + prototype, next total effect = total effect + prototype. The goal
is tested on each child as it is generated.

Search nodes carry their accumulated effect only on :attr:`Goal.effect_index` (the goal
never reads the rest), and the finished plan is *replayed* through the model along its
action sequence to recover the full predicted entities and effects of its steps, so the
search never stores full feature vectors of nodes that are no longer on its frontier.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError, DataError
from affexp.planning.bounds import StepBounds
from affexp.planning.goals import Goal
from affexp.planning.tree import SearchTree
from affexp.protocols import Predictor
from affexp.types import Plan, PlanStep


def check_max_depth(value: Any, strategy: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"planner {strategy!r} max_depth must be an integer >= 1, got {value!r}")


def check_batch_size(value: Any, strategy: str) -> None:
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
        raise ConfigError(f"planner {strategy!r} batch_size must be null or an integer >= 1, got {value!r}")


def check_inputs(model: Predictor, entity: np.ndarray, goal: Goal) -> np.ndarray:
    """The start entity as a float ``(F,)`` array, after checking it against goal and model."""
    e = np.asarray(entity, dtype=np.float64)
    n = goal.layout.n_features
    if e.shape != (n,):
        raise ConfigError(f"start entity has shape {e.shape}; the goal's feature layout needs ({n},)")
    if not np.all(np.isfinite(e)):
        raise ConfigError("start entity has NaN or infinite features; check the feature extractor")
    if not tuple(model.actions):
        raise ConfigError("the model has no actions to plan with")
    if goal.effect_id is not None and goal.effect_id.action not in model.actions:
        raise ConfigError(f"goal effect_id names action {goal.effect_id.action!r}; the model's actions are "
                          f"{', '.join(model.actions)}")
    return e


def predict(model: Predictor, action: str, entities: np.ndarray,
            batch_size: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``model.predict_action`` with its output checked, in chunks of ``batch_size``."""
    n, f = entities.shape
    step = n if batch_size is None else batch_size
    ids_parts, eff_parts = [], []
    for lo in range(0, n, max(step, 1)):
        ids, eff = model.predict_action(action, entities[lo:lo + step])
        ids = np.asarray(ids).reshape(-1)
        eff = np.asarray(eff, dtype=np.float64)
        m = min(step, n - lo)
        if ids.shape != (m,) or eff.shape != (m, f):
            raise DataError(f"model.predict_action({action!r}) returned ids {ids.shape} and effects {eff.shape} "
                            f"for {m} entities; expected ({m},) and ({m}, {f})")
        ids_parts.append(ids.astype(np.int64))
        eff_parts.append(eff)
    if len(eff_parts) == 1:
        return ids_parts[0], eff_parts[0]
    return np.concatenate(ids_parts), np.concatenate(eff_parts)


@dataclass
class Expansion:
    """The children of one batch of nodes, action-major (all children by action 0 first).

    ``entities[j]`` and ``effects[j]`` are the vectors of child ``kept[j]``: only the
    children of parents the caller wants to expand further keep their vectors.
    """

    ids: np.ndarray
    kept: np.ndarray
    entities: np.ndarray
    effects: np.ndarray
    satisfied: np.ndarray
    distance: np.ndarray
    steps: np.ndarray | None
    calls: int


def expand(model: Predictor, goal: Goal, tree: SearchTree, parents: np.ndarray, entities: np.ndarray,
           effects: np.ndarray, *, batch_size: int | None = None, bounds: StepBounds | None = None,
           keep: bool | np.ndarray = True) -> Expansion:
    """Generate, add to ``tree`` and goal-test every child of ``parents``.

    ``entities`` ``(B, F)`` and ``effects`` ``(B, len(goal.effect_index))`` belong to
    ``parents``. ``keep`` (one flag, or one per parent) says whose children keep their
    vectors; the others' are dropped as soon as they are tested, so the last level of a
    search never holds ``5 B`` full feature vectors. With ``bounds``, ``steps`` holds
    :meth:`Goal.steps_needed` of each child.
    """
    n, n_actions = len(parents), len(model.actions)
    kp = np.flatnonzero(np.broadcast_to(np.asarray(keep, dtype=bool), (n,)))
    out_ent = np.empty((n_actions * kp.size, entities.shape[1]))
    out_eff = np.empty((n_actions * kp.size, goal.effect_index.size))
    ids_l, sat_l, dist_l, steps_l = [], [], [], []
    calls = 0
    for a, action in enumerate(model.actions):
        eids, eff = predict(model, action, entities, batch_size)
        calls += math.ceil(n / (batch_size or n))
        rows = slice(a * kp.size, (a + 1) * kp.size)
        if kp.size == n:                      # write the children straight into the output
            nxt = np.add(entities, eff, out=out_ent[rows])
        else:
            nxt = entities + eff
            out_ent[rows] = nxt[kp]
        nxt_eff = effects + eff[:, goal.effect_index]
        del eff
        out_eff[rows] = nxt_eff[kp]
        sat = goal.satisfied(nxt, nxt_eff, action, eids)
        dist = goal.distance(nxt, nxt_eff, action, eids)
        err = goal.error(nxt, nxt_eff, action, eids)
        ids_l.append(tree.add(parents, a, eids, dist, err, sat))
        sat_l.append(sat)
        dist_l.append(dist)
        if bounds is not None:
            steps_l.append(goal.steps_needed(nxt, nxt_eff, bounds, action, eids))
        del nxt
    return Expansion(
        ids=np.concatenate(ids_l),
        kept=(np.arange(n_actions)[:, None] * n + kp[None, :]).ravel(),
        entities=out_ent,
        effects=out_eff,
        satisfied=np.concatenate(sat_l),
        distance=np.concatenate(dist_l),
        steps=np.concatenate(steps_l) if bounds is not None else None,
        calls=calls,
    )


def start_tree(model: Predictor, goal: Goal, entity: np.ndarray) -> tuple[SearchTree, np.ndarray]:
    """The tree holding only the start node, and the start node's (empty) compact effect."""
    ent = entity[None, :]
    eff = np.zeros((1, goal.effect_index.size))
    tree = SearchTree(len(model.actions), float(goal.distance(ent, eff)[0]), float(goal.error(ent, eff)[0]),
                      bool(goal.satisfied(ent, eff)[0]))
    return tree, eff


def replay(model: Predictor, tree: SearchTree, entity: np.ndarray, node: int) -> tuple[list[PlanStep], np.ndarray]:
    """Re-predict the action sequence leading to ``node``, step by step, from ``entity``."""
    e = entity.copy()
    total = np.zeros_like(entity)
    steps = []
    for i in tree.path(node):
        action = model.actions[int(tree.action[i])]
        ids, eff = predict(model, action, e[None, :])
        if int(ids[0]) != int(tree.effect_id[i]):
            raise DataError(f"model predicted effect id {int(ids[0])} for {action!r} on replay but "
                            f"{int(tree.effect_id[i])} during search; its predictions must be deterministic "
                            f"and independent of the batch")
        e = e + eff[0]
        total = total + eff[0]
        steps.append(PlanStep(action, int(ids[0]), e.copy(), eff[0].copy()))
    return steps, total


def summarise(model: Predictor, tree: SearchTree, nodes: Sequence[int]) -> list[dict[str, Any]]:
    """Plain descriptions of plans (for ``stats['plans']``), in the given order."""
    return [{
        "actions": [model.actions[a] for a in tree.actions_of(int(n))],
        "effect_ids": [int(tree.effect_id[i]) for i in tree.path(int(n))],
        "goal_distance": float(tree.error[int(n)]),
    } for n in nodes]


def finish(model: Predictor, tree: SearchTree, entity: np.ndarray, best: int | None, *, started: float,
           nodes_expanded: int, stats: dict[str, Any]) -> Plan:
    """The Plan for ``best`` (a satisfied node) or a failed Plan when ``best`` is None."""
    stats = dict(stats)
    stats.setdefault("nodes_generated", tree.size)
    if best is None:
        finite = np.isfinite(tree.distance)
        if finite.any():
            closest = int(np.flatnonzero(finite)[np.argmin(tree.distance[finite])])
            stats["closest"] = {**summarise(model, tree, [closest])[0], "distance": float(tree.distance[closest])}
        return Plan(found=False, steps=(), total_effect=None, goal_distance=math.inf, nodes_expanded=nodes_expanded,
                    seconds=time.perf_counter() - started, stats=stats)
    steps, total = replay(model, tree, entity, best)
    return Plan(found=True, steps=tuple(steps), total_effect=total, goal_distance=float(tree.error[best]),
                nodes_expanded=nodes_expanded, seconds=time.perf_counter() - started, stats=stats)
