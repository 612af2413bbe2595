"""What the built-in planners share: their common parameters, checks, states and budget.

Both ``bfs`` and ``best_first`` take ``max_depth``, the budget (``max_nodes``,
``max_memory_mb``), ``batch_size`` and the three switches of
:mod:`affexp.planning.states` (``compact``, ``prune_noops`` with ``noop_tolerance``,
``merge_states`` with ``merge_tolerance``) and the plan check (``min_agreement``,
``rollouts``, ``max_plans_checked``: :mod:`affexp.planning.plan_check`),
``prefer_sequences``, ``skip_reversals`` (:mod:`affexp.planning.canonical`) and
``min_last_change`` (:func:`last_change_for`). A plugin planner may subclass
:class:`BudgetedSearch` to get the same parameters and their one-line config errors.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.planning import budget as bud
from affexp.planning.canonical import redundant_steps, reversals
from affexp.planning.expansion import check_batch_size, check_max_depth
from affexp.planning.goals import Goal
from affexp.planning.plan_check import NeighborRollouts, check_agreement
from affexp.planning.states import MIN_MERGE_TOLERANCE, SearchSpace, check_flag, check_tolerance
from affexp.protocols import Predictor

#: Default no-op tolerance: the thesis' 2 % relevance threshold (fraction of max_change).
NOOP_TOLERANCE = 0.02
#: Default merge grid: a millionth of each feature's max_change (8 um of an 8 m range).
MERGE_TOLERANCE = 1e-6


class BudgetedSearch:
    """Base of the built-in search strategies (scikit-learn style: ``__init__`` stores its
    keyword arguments unchanged; :meth:`get_params` reads them back)."""

    name = "search"
    max_depth: int
    max_nodes: int
    max_memory_mb: float
    batch_size: int | None
    compact: bool
    prune_noops: bool
    noop_tolerance: float
    merge_states: bool
    merge_tolerance: float
    min_agreement: float | None
    rollouts: int
    max_plans_checked: int | None
    prefer_sequences: bool | list[str]
    skip_reversals: bool
    min_last_change: float | dict[str, float] | None

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        names = [p for p in inspect.signature(type(self).__init__).parameters if p != "self"]
        return {p: getattr(self, p) for p in names}

    def _check_common(self) -> None:
        check_max_depth(self.max_depth, self.name)
        check_batch_size(self.batch_size, self.name)
        bud.check_params(self.name, self.max_nodes, self.max_memory_mb)
        for key in ("compact", "prune_noops", "merge_states"):
            check_flag(getattr(self, key), key, self.name)
        check_flag(getattr(self, "skip_reversals", False), "skip_reversals", self.name)
        prefer = getattr(self, "prefer_sequences", False)
        if not isinstance(prefer, bool) and not (isinstance(prefer, Sequence) and not isinstance(prefer, str)
                                                 and all(isinstance(s, str) for s in prefer)):
            raise ConfigError(f"planner {self.name!r} prefer_sequences must be true, false or a list of sequence "
                              f"behaviours (e.g. [move-forward+move-forward]), got {prefer!r}")
        check_tolerance(self.noop_tolerance, "noop_tolerance", self.name)
        check_tolerance(self.merge_tolerance, "merge_tolerance", self.name, MIN_MERGE_TOLERANCE)
        check_agreement(getattr(self, "min_agreement", None), getattr(self, "rollouts", 5), self.name,
                        getattr(self, "max_plans_checked", None))
        check_last_change(getattr(self, "min_last_change", None), self.name)

    def _space(self, model: Predictor, goal: Goal, entity: np.ndarray | None = None) -> SearchSpace:
        """The search's states; with ``min_agreement`` set (and the start ``entity``), the plan
        check of :mod:`affexp.planning.plan_check` too."""
        space = SearchSpace.build(model, goal, compact=self.compact,
                                  noop_tolerance=self.noop_tolerance if self.prune_noops else None,
                                  merge_tolerance=self.merge_tolerance if self.merge_states else None)
        prefer, reverse = getattr(self, "prefer_sequences", False), getattr(self, "skip_reversals", False)
        if prefer or reverse:
            undo = reversals(model, goal.layout, self.noop_tolerance) if reverse else frozenset()
            space.redundant = redundant_steps(model.actions, sequences=prefer, undo=undo)
        space.min_last_change = last_change_for(getattr(self, "min_last_change", None), getattr(goal, "name", ""))
        if getattr(self, "min_agreement", None) is not None and entity is not None:
            space.check = NeighborRollouts(model, entity, goal, self.rollouts, float(self.min_agreement),
                                           getattr(self, "max_plans_checked", None))
        return space

    def _budget(self, space: SearchSpace) -> bud.NodeBudget:
        """Checked before the search starts: the node budget that fits the memory budget."""
        return bud.node_budget(self.name, max_nodes=self.max_nodes, max_memory_mb=self.max_memory_mb,
                               max_depth=self.max_depth, n_actions=len(space.model.actions),
                               state_floats=space.width + space.goal.effect_index.size,
                               entity_floats=space.width, batch_size=self.batch_size)

    def _stats(self, space: SearchSpace, budget: bud.NodeBudget) -> dict[str, Any]:
        return {"strategy": self.name, "max_depth": self.max_depth, **space.describe(),
                "node_budget": budget.nodes, "memory_estimate_mb": round(budget.memory_mb, 1)}


def check_last_change(value: Any, strategy: str) -> None:
    """``min_last_change`` is null, a number >= 0, or a mapping of goal names to such numbers."""
    if isinstance(value, Mapping):
        for goal, v in value.items():
            if not isinstance(goal, str):
                raise ConfigError(f"planner {strategy!r} min_last_change maps goal names to numbers "
                                  f"(e.g. {{stack: 1.0}}); got the key {goal!r}")
            check_tolerance(v, f"min_last_change.{goal}", strategy)
    elif value is not None:
        check_tolerance(value, "min_last_change", strategy)


def last_change_for(value: Any, goal_name: str) -> float | None:
    """The ``min_last_change`` that applies to the goal named ``goal_name`` (None: no rule).

    A plan counts only if its last step changes what the goal measures by at least this
    many of the goal's scales (:meth:`~affexp.planning.goals.Goal.deviation` between the
    step's node and its parent). Below 1 the goal cannot tell the two apart: the parent was
    as good as the plan and was not a plan, so the step only tipped a prediction over the
    goal's bound. Measured on the stack scenes (docs/science.md, "A last step that changes
    nothing"): drops after a drop, predicted from a view where the crane had already let
    go, and drives that bring a single box under the 0.25 m bound.
    """
    if isinstance(value, Mapping):
        value = value.get(goal_name)
    return None if value is None else float(value)
