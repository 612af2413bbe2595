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
one model call per action. ``max_nodes`` caps the expansions; a capped search reports
``stats['truncated'] = True`` and returns the best plan it has found, without the guarantee.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from affexp.errors import ConfigError
from affexp.planning import expansion as ex
from affexp.planning.bounds import step_bounds
from affexp.planning.goals import Goal
from affexp.planning.visual import log_search_tree
from affexp.protocols import Predictor
from affexp.recording import Recorder
from affexp.types import Plan

_F_TIE = 1e-9


class BestFirstSearch:
    """Batched A* with an admissible step-count heuristic.

    ``max_depth``: longest plan considered. ``weight``: multiplies the heuristic in the
    expansion order (>= 0). ``max_nodes``: most nodes expanded before giving up.
    ``batch_size``: most nodes per model call (null: every node of the batch).
    """

    def __init__(self, max_depth: int = 5, weight: float = 1.0, max_nodes: int = 10000,
                 batch_size: int | None = None):
        self.max_depth = max_depth
        self.weight = weight
        self.max_nodes = max_nodes
        self.batch_size = batch_size
        self._check_params()

    def _check_params(self) -> None:
        ex.check_max_depth(self.max_depth, "best_first")
        ex.check_batch_size(self.batch_size, "best_first")
        if isinstance(self.weight, bool) or not isinstance(self.weight, (int, float)) \
                or not math.isfinite(self.weight) or self.weight < 0:
            raise ConfigError(f"planner 'best_first' weight must be a finite number >= 0, got {self.weight!r}")
        if isinstance(self.max_nodes, bool) or not isinstance(self.max_nodes, int) or self.max_nodes < 1:
            raise ConfigError(f"planner 'best_first' max_nodes must be an integer >= 1, got {self.max_nodes!r}")

    def get_params(self, deep: bool = True) -> dict[str, object]:
        return {"max_depth": self.max_depth, "weight": self.weight, "max_nodes": self.max_nodes,
                "batch_size": self.batch_size}

    def plan(self, model: Predictor, entity: np.ndarray, goal: Goal, recorder: Recorder | None = None) -> Plan:
        self._check_params()
        started = time.perf_counter()
        entity = ex.check_inputs(model, entity, goal)
        bounds = step_bounds(model, goal.layout)
        tree, effects = ex.start_tree(model, goal, entity)
        stats: dict[str, object] = {"strategy": "best_first", "weight": self.weight, "max_depth": self.max_depth,
                                    "bounds": bounds.source}
        if tree.satisfied[0]:
            return ex.finish(model, tree, entity, 0, started=started, nodes_expanded=0,
                             stats={**stats, "expanded_per_depth": [], "model_calls": 0})

        w = float(self.weight)
        h0 = float(goal.steps_needed(entity[None, :], effects, bounds)[0])
        # open list: (f, node id) -> node's vectors, depth and heuristic
        heap: list[tuple[float, int]] = []
        nodes: dict[int, tuple[np.ndarray, np.ndarray, int, float]] = {}
        if h0 <= self.max_depth:
            heap.append((w * h0, 0))
            nodes[0] = (entity, effects[0], 0, h0)
        best: int | None = None
        bound = self.max_depth          # deepest plan still worth finding
        expanded_per_depth = [0] * self.max_depth
        calls = pruned = 0
        truncated = False
        while heap:
            f0 = heap[0][0]
            if f0 / max(w, 1.0) > bound + _F_TIE:
                break                   # every open node needs more than `bound` steps
            if sum(expanded_per_depth) >= self.max_nodes:
                truncated = True
                break
            batch = []
            while heap and heap[0][0] <= f0 + _F_TIE:
                _, nid = heapq.heappop(heap)
                ent, eff, g, h = nodes.pop(nid)
                if g + h <= bound and g < bound:
                    batch.append((nid, ent, eff, g))
                else:
                    pruned += 1
            if not batch:
                continue
            room = self.max_nodes - sum(expanded_per_depth)
            if len(batch) > room:
                batch, truncated = batch[:room], True
            depth = np.array([b[3] for b in batch])
            kids = ex.expand(model, goal, tree, np.array([b[0] for b in batch]), np.stack([b[1] for b in batch]),
                             np.stack([b[2] for b in batch]), batch_size=self.batch_size, bounds=bounds,
                             keep=depth + 1 < self.max_depth)
            del batch
            calls += kids.calls
            for g in depth:
                expanded_per_depth[int(g)] += 1
            kid_depth = np.tile(depth + 1, len(model.actions))
            hits = kids.ids[kids.satisfied]
            if hits.size:
                ranked = tree.ranked(hits if best is None else np.append(hits, best))
                best = int(ranked[0])
                bound = int(tree.depth[best])
            h = kids.steps
            keep = ~kids.satisfied & (kid_depth < self.max_depth) & (kid_depth + h <= bound)
            pruned += int((~kids.satisfied).sum() - keep.sum())
            f = kid_depth + w * h
            row_of = np.full(len(kids.ids), -1)
            row_of[kids.kept] = np.arange(kids.kept.size)
            chosen = np.flatnonzero(keep)
            # copy only the children that go on the open list, so the batch's arrays are freed
            ent, eff = kids.entities[row_of[chosen]], kids.effects[row_of[chosen]]
            for j, i in enumerate(chosen.tolist()):
                nid = int(kids.ids[i])
                nodes[nid] = (ent[j], eff[j], int(kid_depth[i]), float(h[i]))
                heapq.heappush(heap, (float(f[i]), nid))
            del kids
            if truncated:
                break

        stats.update(expanded_per_depth=expanded_per_depth, model_calls=calls, pruned=pruned,
                     truncated=truncated, plans_found=int(tree.satisfied[1:].sum()))
        log_search_tree(recorder, tree, best, model.actions)
        return ex.finish(model, tree, entity, best, started=started,
                         nodes_expanded=int(sum(expanded_per_depth)), stats=stats)
