"""``planner=bfs``: the thesis' forward chaining (Algorithm 1), one tree level at a time.

Every action is tried at every node; next entity = entity + predicted effect; the goal
is tested on the entity and on the accumulated effect. Algorithm 1 pops nodes one by one
and calls each action's SVM on a single entity; here a level's nodes go through the
model in chunks (one call per action and chunk), which builds the same tree.

``mode: first`` stops at the first depth that holds a plan and returns the best plan of
that depth (smallest goal error, then Algorithm 1's queue order). ``mode: all`` builds the
whole tree to ``max_depth`` and lists every plan in ``stats['plans']``, best first; the
best is again the shallowest (thesis 7.3.2), so both modes return the same plan. (With the
prunings on, plans that go on from a no-op step or a merged state are not listed.)

By default the states are compact, no-op steps are not expanded and equal states are
merged (:mod:`affexp.planning.states`); with ``compact``, ``prune_noops`` and
``merge_states`` off this is Algorithm 1 as written. The search expands at most the node
budget (:mod:`affexp.planning.budget`): level by level, each level in Algorithm 1's queue
order, so that it expands what Algorithm 1 with a node counter would, and then stops with
``stats['status'] = 'budget_exhausted'``.
"""

from __future__ import annotations

import time

import numpy as np

from affexp.errors import ConfigError
from affexp.planning import expansion as ex
from affexp.planning.base import MERGE_TOLERANCE, NOOP_TOLERANCE, BudgetedSearch
from affexp.planning.frontier import Level, MergeTable
from affexp.planning.goals import Goal
from affexp.planning.states import SearchSpace
from affexp.planning.tree import SearchTree
from affexp.planning.visual import log_search_tree
from affexp.protocols import Predictor
from affexp.recording import Recorder
from affexp.types import Plan

MODES = ("first", "all")


class BreadthFirstSearch(BudgetedSearch):
    """Breadth-first forward chaining with batched predictions.

    ``max_depth``: longest plan considered. ``mode``: ``first`` or ``all`` (see the module
    docstring). ``max_nodes``, ``max_memory_mb``: the budget. ``batch_size``: most nodes
    per model call (null: as many as fit in 64 MB of temporaries). ``compact``,
    ``prune_noops``/``noop_tolerance``, ``merge_states``/``merge_tolerance``: see
    :mod:`affexp.planning.states`.
    """

    name = "bfs"

    def __init__(self, max_depth: int = 5, mode: str = "first", max_nodes: int = 10000,
                 max_memory_mb: float = 512, batch_size: int | None = None, compact: bool = True,
                 prune_noops: bool = True, noop_tolerance: float = NOOP_TOLERANCE, merge_states: bool = True,
                 merge_tolerance: float = MERGE_TOLERANCE, min_agreement: float | None = None, rollouts: int = 5,
                 max_plans_checked: int | None = None, prefer_sequences: bool | list[str] = False,
                 skip_reversals: bool = False, min_last_change: float | dict[str, float] | None = None):
        self.max_depth = max_depth
        self.mode = mode
        self.max_nodes = max_nodes
        self.max_memory_mb = max_memory_mb
        self.batch_size = batch_size
        self.compact = compact
        self.prune_noops = prune_noops
        self.noop_tolerance = noop_tolerance
        self.merge_states = merge_states
        self.merge_tolerance = merge_tolerance
        self.min_agreement = min_agreement
        self.rollouts = rollouts
        self.max_plans_checked = max_plans_checked
        self.prefer_sequences = prefer_sequences
        self.skip_reversals = skip_reversals
        self.min_last_change = min_last_change
        self._check_params()

    def _check_params(self) -> None:
        self._check_common()
        if self.mode not in MODES:
            raise ConfigError(f"planner 'bfs' mode must be one of {', '.join(MODES)}, got {self.mode!r}")

    def plan(self, model: Predictor, entity: np.ndarray, goal: Goal, recorder: Recorder | None = None) -> Plan:
        self._check_params()
        started = time.perf_counter()
        entity = ex.check_inputs(model, entity, goal)
        space = self._space(model, goal, entity)
        budget = self._budget(space)
        tree, state, effect = ex.start_tree(space, entity)
        stats = {**self._stats(space, budget), "mode": self.mode}
        if tree.satisfied[0]:
            return ex.finish(model, tree, entity, 0, started=started, nodes_expanded=0, max_depth=self.max_depth,
                             stats={**stats, "expanded_per_depth": [], "model_calls": 0})

        table = MergeTable(tree)
        table.admit(np.array([0]), space.keys(state))
        frontier = Level.root(state, effect)
        found: list[np.ndarray] = []
        expanded_per_depth: list[int] = []
        expanded = calls = noops = merged = 0
        cut = False                                   # the budget left nodes unexpanded
        spent = False                                 # the plan check's budget ended the search
        for depth in range(self.max_depth):
            cut |= frontier.dropped > 0
            if frontier.size == 0:
                break
            last = depth + 1 == self.max_depth
            room_next = budget.nodes - expanded - frontier.size
            level = Level()
            hits_here = False
            for lo in range(0, frontier.size, budget.chunk):
                ids, states, effects = frontier.chunk(lo, lo + budget.chunk)
                kids = ex.expand(space, tree, ids, states, effects, keep=not last)
                del states, effects
                expanded += ids.size
                calls += kids.calls
                noops += int(kids.noop.sum())
                hits = kids.ids[kids.satisfied]
                if hits.size:
                    found.append(hits)
                    hits_here = True
                if space.checks_spent:
                    spent = True                      # no later plan can be accepted
                    break
                if last or (hits_here and self.mode == "first"):
                    continue                          # these children will not be expanded
                merged += _admit(level, table, space, tree, kids)
                del kids
                if level.size > room_next:            # keep only what the budget can expand
                    level = level.cut(tree, room_next)
            expanded_per_depth.append(frontier.size)
            if (hits_here and self.mode == "first") or last or spent:
                break
            frontier = level.cut(tree, room_next)
            del level

        plans = tree.ranked(np.concatenate(found)) if found else np.zeros(0, dtype=np.int64)
        best = int(plans[0]) if plans.size else None
        stats.update(expanded_per_depth=expanded_per_depth, model_calls=calls, plans_found=int(plans.size),
                     noops=noops, merged=merged)
        if self.mode == "all":
            stats["plans"] = ex.summarise(model, tree, plans)
        if space.check is not None:
            stats["plan_check"] = space.check.describe()
        log_search_tree(recorder, tree, best, model.actions)
        exhausted = budget.exhausted(expanded, len(expanded_per_depth) - 1) if cut else None
        return ex.finish(model, tree, entity, best, started=started, nodes_expanded=expanded,
                         max_depth=self.max_depth, stats=stats, exhausted=exhausted,
                         gave_up=space.check.gave_up() if spent else None)


def _admit(level: Level, table: MergeTable, space: SearchSpace, tree: SearchTree, kids: ex.Expansion) -> int:
    """Add the candidate children of ``kids`` to ``level`` (merging equal states); returns
    how many of them, or of the nodes already there, will not be expanded."""
    nodes = kids.ids[kids.candidates]
    kept, superseded = table.admit(nodes, space.keys(kids.states))
    for j in kept:
        level.add(int(nodes[j]), kids.states[j], kids.effects[j], superseded.get(j))
    return nodes.size - len(kept) + len(superseded)
