"""Book-keeping of the nodes a search may still expand: the merge table and bfs's next level.

:class:`MergeTable` maps each state key (:meth:`SearchSpace.keys`) to the best node seen
in that state; :meth:`MergeTable.admit` says which new children to keep (new states, or
better paths to known ones) and which kept node each of them supersedes. :class:`Level`
holds bfs's next frontier, one small array per node (so that dropping a node frees its
memory), and cuts it to the node budget in Algorithm 1's queue order.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np

from affexp.planning.tree import SearchTree


class MergeTable:
    """State key -> the best node (``SearchTree.rank_key``) reached in that state."""

    def __init__(self, tree: SearchTree):
        self.tree = tree
        self.best: dict[Hashable, int] = {}

    def admit(self, nodes: np.ndarray, keys: Sequence[Hashable]) -> tuple[list[int], dict[int, int]]:
        """``(kept, superseded)``: the positions into ``nodes`` to keep, best first, and for
        a kept position the node of the same state it replaces (absent: a new state)."""
        kept: list[int] = []
        superseded: dict[int, int] = {}
        if not keys:
            return list(range(len(nodes))), superseded
        for j in self.tree.order(nodes).tolist():
            node, key = int(nodes[j]), keys[j]
            rep = self.best.get(key)
            if rep is None:
                self.best[key] = node
                kept.append(j)
            elif self.tree.rank_key(node) < self.tree.rank_key(rep):
                self.best[key] = node
                kept.append(j)
                superseded[j] = rep
        return kept, superseded


class Level:
    """The nodes of one depth that bfs will expand: ids, state rows and effect rows."""

    def __init__(self) -> None:
        self.ids: list[int] = []
        self.states: list[np.ndarray] = []
        self.effects: list[np.ndarray] = []
        self._slot: dict[int, int] = {}
        self.dropped = 0          # nodes cut by the budget

    @classmethod
    def root(cls, state: np.ndarray, effect: np.ndarray) -> "Level":
        out = cls()
        out.add(0, state[0], effect[0])
        return out

    @property
    def size(self) -> int:
        return len(self.ids)

    def add(self, node: int, state: np.ndarray, effect: np.ndarray, replaces: int | None = None) -> None:
        """Add ``node`` (a copy of its rows); with ``replaces``, it takes that node's slot
        if that node is here (it is superseded by a better path to the same state)."""
        row = (int(node), np.array(state), np.array(effect))
        slot = None if replaces is None else self._slot.pop(int(replaces), None)
        if slot is None:
            slot = len(self.ids)
            self.ids.append(row[0])
            self.states.append(row[1])
            self.effects.append(row[2])
        else:
            self.ids[slot], self.states[slot], self.effects[slot] = row
        self._slot[row[0]] = slot

    def cut(self, tree: SearchTree, room: int) -> "Level":
        """This level in queue order, with at most ``room`` nodes (the rest counted in ``dropped``)."""
        order = tree.queue_order(np.array(self.ids, dtype=np.int64)).tolist() if self.ids else []
        out = Level()
        out.dropped = self.dropped + max(0, len(order) - room)
        for i in order[:room]:
            out._slot[self.ids[i]] = len(out.ids)
            out.ids.append(self.ids[i])
            out.states.append(self.states[i])
            out.effects.append(self.effects[i])
        return out

    def chunk(self, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (np.array(self.ids[lo:hi], dtype=np.int64), np.stack(self.states[lo:hi]),
                np.stack(self.effects[lo:hi]))
