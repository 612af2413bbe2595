"""The search budget: how many nodes a search may expand, and what that costs in memory.

Every planner takes ``max_nodes`` (most nodes expanded) and ``max_memory_mb`` (most memory
for its own states, tree and temporaries - not the model). Before a search starts,
:func:`node_budget` estimates the bytes per expanded node from the width of the search
states and the number of actions, and lowers the node budget to what fits the memory
budget, so that no ``max_depth`` and no ``max_nodes`` can exhaust the host's memory. A
search that reaches its budget stops and says so (:func:`budget_message`), distinct from
one that proved there is no plan within its depth (:func:`no_plan_message`).

The estimate is an upper bound for the built-in planners: they keep the vectors of at
most ``budget`` nodes at a time (the nodes they may still expand), grow the tree by at
most ``n_actions`` small records per expansion, and send at most ``chunk`` nodes through
the model per call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from affexp.errors import ConfigError

#: ``Plan.stats['status']`` values.
FOUND, NO_PLAN, BUDGET_EXHAUSTED = "found", "no_plan", "budget_exhausted"

_MB = 2 ** 20
# Bytes per generated child outside its state vector: the tree's 8 int64/float64 fields
# (x3: its arrays grow by doubling, old and new side by side) and the merge table's entry
# (a tuple of two 64-bit ints, the node id, the dict slot).
_CHILD_BYTES = 8 * 8 * 3 + 280
# Bytes per node held for expansion besides its vectors: two array headers, a tuple, a heap
# entry and dict slots.
_NODE_BYTES = 600
# Temporaries of one model call may use this much (or an eighth of the budget if smaller).
_CHUNK_BYTES = 64 * _MB


def budget_message(nodes: int, depth: int) -> str:
    """The one-line result of a search that hit its node budget."""
    return f"budget exhausted after {nodes} nodes at depth {depth}"


def no_plan_message(max_depth: int) -> str:
    """The one-line result of a search that tried every plan up to ``max_depth`` actions."""
    return f"no plan within depth {max_depth}"


def check_params(strategy: str, max_nodes: Any, max_memory_mb: Any) -> None:
    if isinstance(max_nodes, bool) or not isinstance(max_nodes, int) or max_nodes < 1:
        raise ConfigError(f"planner {strategy!r} max_nodes must be an integer >= 1, got {max_nodes!r}")
    if isinstance(max_memory_mb, bool) or not isinstance(max_memory_mb, (int, float)) \
            or not math.isfinite(max_memory_mb) or max_memory_mb <= 0:
        raise ConfigError(f"planner {strategy!r} max_memory_mb must be a number > 0, got {max_memory_mb!r}")


def full_tree_expansions(n_actions: int, max_depth: int, cap: int) -> int:
    """Nodes of depth < ``max_depth`` in the complete tree, or ``cap + 1`` if more."""
    total, level = 0, 1
    for _ in range(max_depth):
        total += level
        if total > cap:
            return cap + 1
        level *= n_actions
    return total


@dataclass(frozen=True)
class NodeBudget:
    """What a search may use: ``nodes`` expansions, ``chunk`` nodes per model call.

    ``limit`` names the setting that bounds ``nodes`` (for the budget message);
    ``memory_mb`` is the estimated peak of the search's own memory.
    """

    nodes: int
    chunk: int
    limit: str
    memory_mb: float

    def exhausted(self, nodes: int, depth: int) -> str:
        return f"{budget_message(nodes, depth)} ({self.limit})"


def node_budget(strategy: str, *, max_nodes: int, max_memory_mb: float, max_depth: int, n_actions: int,
                state_floats: int, entity_floats: int, batch_size: int | None) -> NodeBudget:
    """The node budget of one search, checked against the memory budget before it starts.

    ``state_floats``: floats per search state (entity columns plus tracked effect columns);
    ``entity_floats``: entity columns a model call sees. ``batch_size`` (None: automatic)
    is the most nodes per model call.
    """
    memory = float(max_memory_mb) * _MB
    row = 8 * (n_actions * state_floats + 4 * entity_floats)   # one parent's children and temporaries
    if batch_size is None:
        chunk = max(1, int(min(_CHUNK_BYTES, memory / 8) // row))
    else:
        chunk = int(batch_size)
    chunk_bytes = chunk * row
    per_node = 8 * state_floats + n_actions * _CHILD_BYTES + _NODE_BYTES
    fits = int((memory - chunk_bytes) // per_node)
    if fits < 1:
        fix = "lower planner.batch_size or raise" if batch_size is not None else "raise"
        raise ConfigError(f"planner {strategy!r}: max_memory_mb={max_memory_mb} cannot hold one search node of "
                          f"{state_floats} features ({(chunk_bytes + per_node) / _MB:.1f} MB with "
                          f"batch_size={batch_size}); {fix} planner.max_memory_mb")
    tree = full_tree_expansions(n_actions, max_depth, max_nodes)
    nodes = min(max_nodes, tree, fits)
    if fits < min(max_nodes, tree):
        limit = f"planner.max_memory_mb={max_memory_mb} holds {fits} nodes of {state_floats} features"
    else:
        limit = f"planner.max_nodes={max_nodes}"
    return NodeBudget(nodes=nodes, chunk=min(chunk, max(nodes, 1)), limit=limit,
                      memory_mb=(nodes * per_node + min(chunk, nodes) * row) / _MB)
