"""The search tree: who is whose child, by which action, and how close to the goal.

Only small per-node facts are kept (ids, depth, distances), never entities, so a full tree
to depth 5 (3 906 nodes) costs a few hundred kilobytes whatever the feature count. A
node's *code* is its action sequence read as a number in base ``n_actions``; among nodes
of equal depth, ordering by code is the lexicographic order of action sequences, i.e.
Algorithm 1's queue order. It is the last, strategy-independent tie-breaker, so bfs and
best-first return the very same plan. Codes fit in 62 bits up to :attr:`SearchTree.code_depth`
(26 levels for 5 actions); deeper nodes store code -1 and are ordered by their action
sequences instead, so no ``max_depth`` overflows.
"""

from __future__ import annotations

import math

import numpy as np

_FIELDS = {
    "parent": np.int64, "action": np.int64, "effect_id": np.int64, "depth": np.int64, "code": np.int64,
    "distance": np.float64, "error": np.float64, "satisfied": np.bool_,
}


class SearchTree:
    """Append-only arrays of node facts; node 0 is the start entity."""

    def __init__(self, n_actions: int, root_distance: float, root_error: float, root_satisfied: bool):
        self.n_actions = n_actions
        #: Deepest level whose codes fit in an int64 (base ``n_actions`` numbers of 62 bits).
        self.code_depth = 62 if n_actions < 2 else int(62 // math.log2(n_actions))
        self._cap = 256
        self._data = {k: np.zeros(self._cap, dtype=t) for k, t in _FIELDS.items()}
        self.size = 0
        self.add(np.array([-1]), -1, np.array([-1]), np.array([root_distance]), np.array([root_error]),
                 np.array([root_satisfied]))

    def _view(self, name: str) -> np.ndarray:
        return self._data[name][: self.size]

    @property
    def parent(self) -> np.ndarray:
        return self._view("parent")

    @property
    def action(self) -> np.ndarray:
        """Index into the model's actions of the step leading to each node (-1: root)."""
        return self._view("action")

    @property
    def effect_id(self) -> np.ndarray:
        return self._view("effect_id")

    @property
    def depth(self) -> np.ndarray:
        return self._view("depth")

    @property
    def code(self) -> np.ndarray:
        return self._view("code")

    @property
    def distance(self) -> np.ndarray:
        """:meth:`Goal.distance` of each node (0 when it satisfies the goal)."""
        return self._view("distance")

    @property
    def error(self) -> np.ndarray:
        """:meth:`Goal.error` of each node (how far from the targets)."""
        return self._view("error")

    @property
    def satisfied(self) -> np.ndarray:
        return self._view("satisfied")

    def add(self, parents: np.ndarray, action: int, effect_ids: np.ndarray, distance: np.ndarray,
            error: np.ndarray, satisfied: np.ndarray) -> np.ndarray:
        """Append the children of ``parents`` by one action; returns their node ids."""
        n = len(parents)
        while self.size + n > self._cap:
            self._cap *= 2
            for k, arr in self._data.items():
                grown = np.zeros(self._cap, dtype=arr.dtype)
                grown[: self.size] = arr[: self.size]
                self._data[k] = grown
        sl = slice(self.size, self.size + n)
        d = self._data
        d["parent"][sl] = parents
        d["action"][sl] = action
        d["effect_id"][sl] = effect_ids
        if action < 0:  # the root
            d["depth"][sl] = 0
            d["code"][sl] = 0
        else:
            depth = d["depth"][parents] + 1
            d["depth"][sl] = depth
            d["code"][sl] = np.where(depth <= self.code_depth, d["code"][parents] * self.n_actions + action, -1)
        d["distance"][sl] = distance
        d["error"][sl] = error
        d["satisfied"][sl] = satisfied
        ids = np.arange(self.size, self.size + n)
        self.size += n
        return ids

    def path(self, node: int) -> list[int]:
        """Node ids from the root's first child down to ``node`` (empty for the root)."""
        out = []
        parent = self._data["parent"]
        while node > 0:
            out.append(int(node))
            node = int(parent[node])
        return out[::-1]

    def actions_of(self, node: int) -> list[int]:
        return [int(self._data["action"][i]) for i in self.path(node)]

    def ranked(self, nodes: np.ndarray) -> np.ndarray:
        """``nodes`` sorted best first: shallowest, then smallest error, then queue order.

        Errors are rounded to 1e-9 so that float noise between strategies cannot reorder
        two plans that are equally good.
        """
        nodes = np.asarray(nodes, dtype=np.int64)
        d = self._data
        deep = d["depth"][nodes] > self.code_depth
        if deep.any():  # rare: plans longer than code_depth; order those by action sequence
            return np.array(sorted(nodes.tolist(), key=self.rank_key), dtype=np.int64)
        return nodes[np.lexsort((d["code"][nodes], np.round(d["error"][nodes], 9), d["depth"][nodes]))]

    def order(self, nodes: np.ndarray) -> np.ndarray:
        """Positions that sort ``nodes`` as :meth:`ranked` does."""
        nodes = np.asarray(nodes, dtype=np.int64)
        d = self._data
        if np.any(d["depth"][nodes] > self.code_depth):
            return np.array(sorted(range(nodes.size), key=lambda j: self.rank_key(int(nodes[j]))), dtype=np.int64)
        return np.lexsort((d["code"][nodes], np.round(d["error"][nodes], 9), d["depth"][nodes]))

    def queue_order(self, nodes: np.ndarray) -> np.ndarray:
        """Positions that sort ``nodes`` of one depth in Algorithm 1's queue order."""
        nodes = np.asarray(nodes, dtype=np.int64)
        if nodes.size and int(self._data["depth"][nodes[0]]) > self.code_depth:
            return np.array(sorted(range(nodes.size), key=lambda j: self.actions_of(int(nodes[j]))), dtype=np.int64)
        return np.argsort(self._data["code"][nodes], kind="stable")

    def rank_key(self, node: int) -> tuple:
        """The sort key of :meth:`ranked` for one node (smaller is better)."""
        d = self._data
        depth = int(d["depth"][node])
        order = int(d["code"][node]) if depth <= self.code_depth else tuple(self.actions_of(node))
        return depth, float(np.round(d["error"][node], 9)), order
