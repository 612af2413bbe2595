"""``planner=best_first``: A* over the same tree, with a goal-distance heuristic.

Thesis 7.7 names the weakness of Algorithm 1: every action is expanded at every node,
relevant or not. Here a node is expanded in order of ``f = depth + weight * h`` where
``h`` = :meth:`Goal.steps_needed`, a lower bound on the actions still needed, computed
from how far each goal feature is from its band and how much one action can change it
(:mod:`affexp.planning.bounds`). Nodes that cannot reach the goal within ``max_depth`` (or
within the depth of the best plan found so far) are never expanded.

What it guarantees: when every predicted effect lies within the step bounds, the plan is
exactly bfs's best plan (shallowest, then smallest goal error, then queue order), for any
``weight``. The weight only changes the order of expansion: 1 is A* (fewest expansions
to prove the best plan when h is consistent), above 1 dives towards a first plan sooner,
0 is breadth-first order with pruning. All nodes of equal ``f`` are expanded together,
in chunks of one model call per action.

States are compact, no-op steps are not expanded and equal states are merged as in bfs
(:mod:`affexp.planning.states`; a better path to a known state replaces the open node or
reopens the state). The node budget (:mod:`affexp.planning.budget`) caps the expansions
and the open list: a search it stops reports ``stats['status'] = 'budget_exhausted'``
(``stats['truncated'] = True``) and returns the best plan it has found, without the
guarantee.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from affexp.errors import ConfigError
from affexp.planning import expansion as ex
from affexp.planning.base import MERGE_TOLERANCE, NOOP_TOLERANCE, BudgetedSearch
from affexp.planning.bounds import StepBounds, step_bounds
from affexp.planning.budget import NodeBudget
from affexp.planning.frontier import MergeTable
from affexp.planning.goals import Goal
from affexp.planning.states import SearchSpace
from affexp.planning.tree import SearchTree
from affexp.planning.visual import log_search_tree
from affexp.protocols import Predictor
from affexp.recording import Recorder
from affexp.types import Plan

_F_TIE = 1e-9


class BestFirstSearch(BudgetedSearch):
    """Batched A* with an admissible step-count heuristic.

    ``max_depth``: longest plan considered. ``weight``: multiplies the heuristic in the
    expansion order (>= 0). ``max_nodes``, ``max_memory_mb``: the budget. ``batch_size``:
    most nodes per model call (null: as many as fit in 64 MB of temporaries). ``compact``,
    ``prune_noops``/``noop_tolerance``, ``merge_states``/``merge_tolerance``: see
    :mod:`affexp.planning.states`.
    """

    name = "best_first"

    def __init__(self, max_depth: int = 5, weight: float = 1.0, max_nodes: int = 10000,
                 max_memory_mb: float = 512, batch_size: int | None = None, compact: bool = True,
                 prune_noops: bool = True, noop_tolerance: float = NOOP_TOLERANCE, merge_states: bool = True,
                 merge_tolerance: float = MERGE_TOLERANCE, min_agreement: float | None = None, rollouts: int = 5,
                 max_plans_checked: int | None = None, prefer_sequences: bool | list[str] = False,
                 skip_reversals: bool = False, min_last_change: float | dict[str, float] | None = None):
        self.max_depth = max_depth
        self.weight = weight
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
        if isinstance(self.weight, bool) or not isinstance(self.weight, (int, float)) \
                or not math.isfinite(self.weight) or self.weight < 0:
            raise ConfigError(f"planner 'best_first' weight must be a finite number >= 0, got {self.weight!r}")

    def plan(self, model: Predictor, entity: np.ndarray, goal: Goal, recorder: Recorder | None = None) -> Plan:
        self._check_params()
        started = time.perf_counter()
        entity = ex.check_inputs(model, entity, goal)
        bounds = step_bounds(model, goal.layout)
        space = self._space(model, goal, entity)
        budget = self._budget(space)
        tree, state, effect = ex.start_tree(space, entity)
        stats = {**self._stats(space, budget), "weight": self.weight, "bounds": bounds.source}
        if tree.satisfied[0]:
            return ex.finish(model, tree, entity, 0, started=started, nodes_expanded=0, max_depth=self.max_depth,
                             stats={**stats, "expanded_per_depth": [], "model_calls": 0})

        search = _AStar(self, space, tree, bounds, budget)
        search.run(state, effect)
        stats.update(expanded_per_depth=search.expanded_per_depth, model_calls=search.calls, pruned=search.pruned,
                     noops=search.noops, merged=search.merged, plans_found=int(tree.satisfied[1:].sum()))
        if space.check is not None:
            stats["plan_check"] = space.check.describe()
        log_search_tree(recorder, tree, search.best, model.actions)
        spent = space.checks_spent
        return ex.finish(model, tree, entity, search.best, started=started, nodes_expanded=search.expanded,
                         max_depth=self.max_depth, stats=stats, exhausted=None if spent else search.exhausted(),
                         gave_up=space.check.gave_up() if spent else None)


class _AStar:
    """One best-first search: the open list, the merge table and the counters."""

    def __init__(self, strategy: BestFirstSearch, space: SearchSpace, tree: SearchTree, bounds: StepBounds,
                 budget: NodeBudget):
        self.space, self.tree, self.bounds, self.budget = space, tree, bounds, budget
        self.max_depth, self.w = strategy.max_depth, float(strategy.weight)
        self.heap: list[tuple[float, int]] = []
        self.open: dict[int, tuple[np.ndarray, np.ndarray, int, float]] = {}   # node -> state, effect, g, h
        self.table = MergeTable(tree)
        self.best: int | None = None
        self.bound = self.max_depth          # deepest plan still worth finding
        self.expanded_per_depth: list[int] = []
        self.expanded = self.calls = self.pruned = self.noops = self.merged = 0
        self.dropped_gh = math.inf           # smallest depth + h of a node the budget left unexpanded

    def run(self, state: np.ndarray, effect: np.ndarray) -> None:
        space = self.space
        h0 = float(space.goal.steps_needed(state, effect, self.bounds)[0])
        self.table.admit(np.array([0]), space.keys(state))
        if h0 <= self.max_depth:
            self._push(0, state[0], effect[0], 0, h0)
        while self.heap:
            f0 = self.heap[0][0]
            if f0 / max(self.w, 1.0) > self.bound + _F_TIE:
                break                   # every open node needs more than `bound` steps
            batch = self._pop_batch(f0)
            room = self.budget.nodes - self.expanded
            if len(batch) > room:
                self._drop(batch[room:])
                batch = batch[:room]
            for lo in range(0, len(batch), self.budget.chunk):
                self._expand(batch[lo:lo + self.budget.chunk])
                if space.checks_spent:
                    return              # the plan check's budget: no later plan can be accepted
                # keep only what the budget can still expand (the rest of the batch included)
                self._trim(self.budget.nodes - self.expanded - max(0, len(batch) - lo - self.budget.chunk))
            if self.expanded >= self.budget.nodes:
                self._drop([(nid, *self.open[nid]) for _, nid in self.heap if nid in self.open])
                break

    def exhausted(self) -> str | None:
        """The budget message if the budget left a node unexpanded that could still matter."""
        if self.dropped_gh <= self.bound:
            return self.budget.exhausted(self.expanded, len(self.expanded_per_depth) - 1)
        return None

    def _push(self, nid: int, state: np.ndarray, effect: np.ndarray, g: int, h: float) -> None:
        self.open[nid] = (np.array(state), np.array(effect), g, h)
        heapq.heappush(self.heap, (g + self.w * h, nid))

    def _pop_batch(self, f0: float) -> list[tuple[int, np.ndarray, np.ndarray, int, float]]:
        batch = []
        while self.heap and self.heap[0][0] <= f0 + _F_TIE:
            _, nid = heapq.heappop(self.heap)
            node = self.open.pop(nid, None)
            if node is None:
                continue                # superseded by a better path to its state
            _, _, g, h = node
            if g + h <= self.bound and g < self.bound:
                batch.append((nid, *node))
            else:
                self.pruned += 1
        return batch

    def _drop(self, nodes: list[tuple[int, np.ndarray, np.ndarray, int, float]]) -> None:
        for nid, _, _, g, h in nodes:
            self.open.pop(nid, None)
            self.dropped_gh = min(self.dropped_gh, g + h)

    def _trim(self, room: int) -> None:
        """Keep only the ``room`` open nodes that would be expanded first: no more can be."""
        if len(self.open) <= room:
            return
        live = [e for e in self.heap if e[1] in self.open]
        keep = heapq.nsmallest(room, live)
        kept = {nid for _, nid in keep}
        self._drop([(nid, *self.open[nid]) for _, nid in live if nid not in kept])
        self.heap = keep                # a sorted list is a heap

    def _expand(self, batch: list[tuple[int, np.ndarray, np.ndarray, int, float]]) -> None:
        space, tree = self.space, self.tree
        ids = np.array([b[0] for b in batch], dtype=np.int64)
        depth = np.array([b[3] for b in batch], dtype=np.int64)
        kids = ex.expand(space, tree, ids, np.stack([b[1] for b in batch]), np.stack([b[2] for b in batch]),
                         bounds=self.bounds, keep=depth + 1 < self.max_depth)
        self.calls += kids.calls
        self.noops += int(kids.noop.sum())
        self.expanded += len(batch)
        for g in depth.tolist():
            while len(self.expanded_per_depth) <= g:
                self.expanded_per_depth.append(0)
            self.expanded_per_depth[g] += 1
        hits = kids.ids[kids.satisfied]
        if hits.size:
            ranked = tree.ranked(hits if self.best is None else np.append(hits, self.best))
            self.best = int(ranked[0])
            self.bound = int(tree.depth[self.best])
        c = kids.candidates
        kid_depth = depth[c % len(batch)] + 1
        h = kids.steps[c]
        sel = np.flatnonzero(~kids.satisfied[c] & (kid_depth < self.max_depth) & (kid_depth + h <= self.bound))
        self.pruned += int((~kids.satisfied[c]).sum()) - sel.size
        nodes = kids.ids[c[sel]]
        kept, superseded = self.table.admit(nodes, space.keys(kids.states[sel]))
        self.merged += sel.size - len(kept)
        for j in kept:
            rep = superseded.get(j)
            if rep is not None and self.open.pop(rep, None) is not None:
                self.merged += 1        # the open node of that state gives way to a better path
            row = int(sel[j])
            self._push(int(nodes[j]), kids.states[row], kids.effects[row], int(kid_depth[row]), float(h[row]))
