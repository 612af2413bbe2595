"""``planner=bfs``: the thesis' forward chaining (Algorithm 1), one tree level at a time.

Every action is tried at every node; next entity = entity + predicted prototype; the goal
is tested on the entity and on the accumulated effect. Algorithm 1 pops nodes one by one
and calls each action's SVM on a single entity; here the whole frontier of a depth goes
through the model in one call per action, which builds the same tree.

``mode: first`` stops at the first depth that holds a plan and returns the best plan of
that depth (smallest goal error, then Algorithm 1's queue order). ``mode: all`` builds the
whole tree to ``max_depth`` and lists every plan in ``stats['plans']``, best first; the
best is again the shallowest (thesis 7.3.2), so both modes return the same plan.
"""

from __future__ import annotations

import time

import numpy as np

from affexp.errors import ConfigError
from affexp.planning import expansion as ex
from affexp.planning.goals import Goal
from affexp.planning.visual import log_search_tree
from affexp.protocols import Predictor
from affexp.recording import Recorder
from affexp.types import Plan

MODES = ("first", "all")


class BreadthFirstSearch:
    """Breadth-first forward chaining with batched predictions.

    ``max_depth``: longest plan considered (plans of up to that many actions are tested).
    ``mode``: ``first`` or ``all`` (see the module docstring).
    ``batch_size``: most nodes sent to the model in one call (null: the whole frontier);
    only a memory cap for very large frontiers of very long feature vectors.
    """

    def __init__(self, max_depth: int = 5, mode: str = "first", batch_size: int | None = None):
        self.max_depth = max_depth
        self.mode = mode
        self.batch_size = batch_size
        self._check_params()

    def _check_params(self) -> None:
        ex.check_max_depth(self.max_depth, "bfs")
        ex.check_batch_size(self.batch_size, "bfs")
        if self.mode not in MODES:
            raise ConfigError(f"planner 'bfs' mode must be one of {', '.join(MODES)}, got {self.mode!r}")

    def get_params(self, deep: bool = True) -> dict[str, object]:
        return {"max_depth": self.max_depth, "mode": self.mode, "batch_size": self.batch_size}

    def plan(self, model: Predictor, entity: np.ndarray, goal: Goal, recorder: Recorder | None = None) -> Plan:
        self._check_params()
        started = time.perf_counter()
        entity = ex.check_inputs(model, entity, goal)
        tree, effects = ex.start_tree(model, goal, entity)
        stats: dict[str, object] = {"strategy": "bfs", "mode": self.mode, "max_depth": self.max_depth}
        if tree.satisfied[0]:
            return ex.finish(model, tree, entity, 0, started=started, nodes_expanded=0,
                             stats={**stats, "expanded_per_depth": [], "model_calls": 0})

        frontier_ids = np.array([0])
        entities = entity[None, :]
        found: list[np.ndarray] = []
        expanded_per_depth: list[int] = []
        calls = 0
        for depth in range(self.max_depth):
            last = depth + 1 == self.max_depth
            kids = ex.expand(model, goal, tree, frontier_ids, entities, effects,
                             batch_size=self.batch_size, keep=not last)
            expanded_per_depth.append(len(frontier_ids))
            calls += kids.calls
            hits = kids.ids[kids.satisfied]
            if hits.size:
                found.append(hits)
                if self.mode == "first":
                    break
            if last:
                break
            frontier_ids, entities, effects = kids.ids[kids.kept], kids.entities, kids.effects

        plans = tree.ranked(np.concatenate(found)) if found else np.zeros(0, dtype=np.int64)
        best = int(plans[0]) if plans.size else None
        stats.update(expanded_per_depth=expanded_per_depth, model_calls=calls, plans_found=int(plans.size))
        if self.mode == "all":
            stats["plans"] = ex.summarise(model, tree, plans)
        log_search_tree(recorder, tree, best, model.actions)
        return ex.finish(model, tree, entity, best, started=started, nodes_expanded=int(sum(expanded_per_depth)),
                         stats=stats)
