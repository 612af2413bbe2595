"""What every search strategy shares: checked inputs, batched expansion, the final Plan.

Expansion follows Algorithm 1 lines 12-18 for a chunk of nodes at once: for each action,
one model call predicts the effect of that action on every node of the chunk; next
state = state + predicted effect, next total effect = total effect + predicted effect.
The goal is tested on each child as it is generated (and, with a plan check, a child
that satisfies it counts only if its plan passes the check: :mod:`affexp.planning.plan_check`).

Search nodes carry the state vectors of :class:`~affexp.planning.states.SearchSpace`
(compact when the model says what it reads) and their accumulated effect only on
:attr:`Goal.effect_index` (the goal never reads the rest). The finished plan is
*replayed* through the full model along its action sequence to recover the full
predicted entities and effects of its steps, so the search never stores full feature
vectors of nodes that are no longer on its frontier.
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
from affexp.planning.budget import BUDGET_EXHAUSTED, FOUND, NO_PLAN, no_plan_message
from affexp.planning.goals import Goal
from affexp.planning.states import SearchSpace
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


def predict(model: Predictor, action: str, entities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``model.predict_action`` with its output checked."""
    m, f = entities.shape
    ids, eff = model.predict_action(action, entities)
    ids = np.asarray(ids).reshape(-1)
    eff = np.asarray(eff, dtype=np.float64)
    if ids.shape != (m,) or eff.shape != (m, f):
        raise DataError(f"model.predict_action({action!r}) returned ids {ids.shape} and effects {eff.shape} "
                        f"for {m} entities; expected ({m},) and ({m}, {f})")
    return ids.astype(np.int64), eff


@dataclass
class Expansion:
    """The children of one chunk of parents, action-major (all children by action 0 first).

    ``ids``, ``satisfied``, ``noop`` (and ``steps`` with bounds) describe every child;
    ``candidates`` are the positions (into ``ids``) of the children that may be expanded
    further - of a parent the caller wants to go on from, and not a no-op - and
    ``states``/``effects`` their vectors, row for row.
    """

    ids: np.ndarray
    satisfied: np.ndarray
    noop: np.ndarray
    steps: np.ndarray | None
    candidates: np.ndarray
    states: np.ndarray
    effects: np.ndarray
    calls: int


def expand(space: SearchSpace, tree: SearchTree, parents: np.ndarray, states: np.ndarray, effects: np.ndarray, *,
           bounds: StepBounds | None = None, keep: bool | np.ndarray = True) -> Expansion:
    """Generate, add to ``tree`` and goal-test every child of ``parents`` (one model call
    per action: the caller sends chunks of the size it can afford).

    ``states`` ``(B, space.width)`` and ``effects`` ``(B, len(goal.effect_index))``
    belong to ``parents``. ``keep`` (one flag, or one per parent) says whose children
    may be expanded further; only those, and only when their step is not a no-op, keep
    their vectors. With ``bounds``, ``steps`` holds :meth:`Goal.steps_needed` of each child.
    """
    model, goal = space.model, space.goal
    n, n_actions = len(parents), len(model.actions)
    keep_parent = np.broadcast_to(np.asarray(keep, dtype=bool), (n,))
    # planner.prefer_sequences / skip_reversals: steps with a twin plan that predicts better
    after = None if space.redundant is None else space.redundant[tree.action[parents]]   # root: -1, last row
    ids_l, sat_l, noop_l, steps_l, cand_l, st_l, ef_l = [], [], [], [], [], [], []
    for a, action in enumerate(model.actions):
        eids, eff = predict(model, action, states)
        nxt = states + eff
        nxt_eff = effects + eff[:, space.effect_cols]
        sat = goal.satisfied(nxt, nxt_eff, action, eids)
        noop = space.noop(action, eff)
        del eff
        skip = np.zeros(n, dtype=bool) if after is None else after[:, a]
        sat &= ~skip                         # no plan, and never expanded (below)
        tipped = None
        if space.min_last_change is not None and sat.any():
            # a last step the goal cannot tell from its parent only tipped a prediction over a bound
            tipped = goal.deviation(nxt, nxt_eff, states, effects) < space.min_last_change
            if space.check is None:
                sat &= ~tipped
        if space.check is not None:
            # A step predicted to change nothing does not complete a plan: it adds nothing to
            # the plan without it (which, if it satisfied the goal, was checked one step sooner).
            sat &= ~noop
            rows = np.flatnonzero(sat)
            if rows.size:
                plans = [[model.actions[i] for i in tree.actions_of(int(parents[r]))] + [action] for r in rows]
                # a tipped plan is turned down by the check, and counts against its budget as
                # any other plan it turns down (it is one more plan that reached the goal in prediction)
                sat[rows] = space.check.accept(plans, None if tipped is None else tipped[rows])
        dist = goal.distance(nxt, nxt_eff, action, eids)
        err = goal.error(nxt, nxt_eff, action, eids)
        ids_l.append(tree.add(parents, a, eids, dist, err, sat))
        sat_l.append(sat)
        noop_l.append(noop)
        if bounds is not None:
            steps_l.append(goal.steps_needed(nxt, nxt_eff, bounds, action, eids))
        rows = np.flatnonzero(keep_parent & ~noop & ~skip)
        cand_l.append(a * n + rows)
        st_l.append(nxt[rows] if rows.size < n else nxt)
        ef_l.append(nxt_eff[rows])
        del nxt
    return Expansion(
        ids=np.concatenate(ids_l),
        satisfied=np.concatenate(sat_l),
        noop=np.concatenate(noop_l),
        steps=np.concatenate(steps_l) if bounds is not None else None,
        candidates=np.concatenate(cand_l),
        states=np.concatenate(st_l) if len(st_l) > 1 else st_l[0],
        effects=np.concatenate(ef_l) if len(ef_l) > 1 else ef_l[0],
        calls=n_actions,
    )


def start_tree(space: SearchSpace, entity: np.ndarray) -> tuple[SearchTree, np.ndarray, np.ndarray]:
    """The tree holding only the start node, its state and its (empty) tracked effect."""
    goal = space.goal
    state = space.start(entity)[None, :]
    eff = np.zeros((1, goal.effect_index.size))
    tree = SearchTree(len(space.model.actions), float(goal.distance(state, eff)[0]),
                      float(goal.error(state, eff)[0]), bool(goal.satisfied(state, eff)[0]))
    return tree, state, eff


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
                            f"{int(tree.effect_id[i])} during search; its predictions must be deterministic, "
                            f"independent of the batch and depend only on the features model.reads() names")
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
           nodes_expanded: int, stats: dict[str, Any], max_depth: int, exhausted: str | None = None,
           gave_up: str | None = None) -> Plan:
    """The Plan for ``best`` (a satisfied node) or a failed Plan when ``best`` is None.

    ``gave_up`` is the plan check's message when its budget of checks stopped the search
    (:attr:`~affexp.planning.plan_check.NeighborRollouts.spent`): no plan, for that reason.

    ``exhausted`` is the budget message when the search stopped at its node budget. The
    result's ``stats`` say how the search ended: ``status`` (``found``, ``no_plan``:
    every plan up to ``max_depth`` actions was tried, or ``budget_exhausted``),
    ``message`` (one line) and ``truncated`` (the budget stopped it; a plan found then is
    the best found so far, not necessarily the best within ``max_depth``).
    """
    stats = dict(stats)
    stats.setdefault("nodes_generated", tree.size)
    stats["truncated"] = exhausted is not None
    if best is None:
        stats["status"] = BUDGET_EXHAUSTED if exhausted and not gave_up else NO_PLAN
        stats["message"] = gave_up or exhausted or f"{no_plan_message(max_depth)} ({nodes_expanded} nodes expanded)"
        finite = np.isfinite(tree.distance)
        if finite.any():
            closest = int(np.flatnonzero(finite)[np.argmin(tree.distance[finite])])
            stats["closest"] = {**summarise(model, tree, [closest])[0], "distance": float(tree.distance[closest])}
        return Plan(found=False, steps=(), total_effect=None, goal_distance=math.inf, nodes_expanded=nodes_expanded,
                    seconds=time.perf_counter() - started, stats=stats)
    steps, total = replay(model, tree, entity, best)
    stats["status"] = FOUND
    stats["message"] = f"plan of {len(steps)} action{'' if len(steps) == 1 else 's'} after {nodes_expanded} nodes" + \
        (f"; {exhausted}, so it is the best plan found so far" if exhausted else "")
    return Plan(found=True, steps=tuple(steps), total_effect=total, goal_distance=float(tree.error[best]),
                nodes_expanded=nodes_expanded, seconds=time.perf_counter() - started, stats=stats)
