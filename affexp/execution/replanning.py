"""Planning again from the middle of an execution (``execute.replan=true``).

A goal written as a total effect ("advance 0.8 m") is about the effect since the *start*
of the execution, while a new search starts from zero effect at the entity perceived
now. :class:`ProgressGoal` therefore adds the effect already achieved (perceived entity
minus start entity) to every effect the search evaluates, which is the thesis'
conversion of an effect goal into an entity goal (section 7.1: "the desired value of a
feature equals the addition of the desired effect onto the current value") done for the
start entity. Entity terms are unaffected: they already speak about the perceived entity.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from affexp import registry
from affexp.planning.goals import Goal
from affexp.protocols import Predictor
from affexp.types import Plan


class ProgressGoal:
    """``goal`` judged on ``achieved + effects``; everything else is the wrapped goal's."""

    def __init__(self, goal: Goal, achieved: np.ndarray):
        self.goal = goal
        self.achieved = np.asarray(achieved, dtype=np.float64)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.goal, name)

    def _shift(self, effects: np.ndarray) -> np.ndarray:
        effects = np.atleast_2d(np.asarray(effects, dtype=np.float64))
        if effects.shape[-1] == self.goal.layout.n_features:
            return effects + self.achieved
        return effects + self.achieved[self.goal.effect_index]

    def satisfied(self, entities: np.ndarray, effects: np.ndarray, *args: Any, **kw: Any) -> np.ndarray:
        return self.goal.satisfied(entities, self._shift(effects), *args, **kw)

    def distance(self, entities: np.ndarray, effects: np.ndarray, *args: Any, **kw: Any) -> np.ndarray:
        return self.goal.distance(entities, self._shift(effects), *args, **kw)

    def error(self, entities: np.ndarray, effects: np.ndarray, *args: Any, **kw: Any) -> np.ndarray:
        return self.goal.error(entities, self._shift(effects), *args, **kw)

    def steps_needed(self, entities: np.ndarray, effects: np.ndarray, *args: Any, **kw: Any) -> np.ndarray:
        return self.goal.steps_needed(entities, self._shift(effects), *args, **kw)

    def deviation(self, entities: np.ndarray, effects: np.ndarray, other_entities: np.ndarray,
                  other_effects: np.ndarray) -> np.ndarray:
        return self.goal.deviation(entities, self._shift(effects), other_entities, self._shift(other_effects))

    def on_columns(self, index: np.ndarray) -> "ProgressGoal":
        """The same progress on compact states: without this the search's compact goal (the
        default, :mod:`affexp.planning.states`) would be the wrapped goal's, and a replan
        would forget what was achieved."""
        return ProgressGoal(self.goal.on_columns(index), self.achieved)


class LookGoal(ProgressGoal):
    """The goal of a search after a look (``execute.look_around``): with compact states (the
    default) the search plans from the new view as from a new start, and its plan check
    (full vectors) judges the replays with the looks' effect counted.

    This is what every look was measured with: until 2026-12-25 :class:`ProgressGoal` itself
    lost its shift on compact states, which was a bug for replanning mid-plan but is the
    looks' measured behaviour. Counting the looks in the search as well, or only their
    motion, took held-out approach from 82 to 79 % (docs/science.md, "Replanning forgot
    what was achieved")."""

    def on_columns(self, index: np.ndarray) -> Goal:
        return self.goal.on_columns(index)


def make_replanner(model: Predictor, goal_cfg: Mapping[str, Any], planner_cfg: Any,
                   recorder: Any = None, progress: type[ProgressGoal] = ProgressGoal
                   ) -> Callable[[np.ndarray, np.ndarray], Plan]:
    """``replanner(entity, achieved) -> Plan`` for the executor (``progress``: the goal's
    wrapper, :class:`LookGoal` for the searches after a look)."""
    layout = getattr(model, "layout")
    goal = Goal.from_config(goal_cfg, layout)
    planner = registry.build("planner", planner_cfg)

    def replan(entity: np.ndarray, achieved: np.ndarray) -> Plan:
        return planner.plan(model, np.asarray(entity), progress(goal, achieved), recorder)

    return replan
