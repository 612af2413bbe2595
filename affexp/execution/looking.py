"""Turning to look when no plan is found (``execute.look_around``).

The scanner sees 180 degrees ahead of its mount, 20 cm in front of the body's centre. An
object beside the robot is then at the edge of the range image or outside it, and no
plan can be read off that scan: the learned effects speak about what is seen. A robot
that finds no plan from where it stands can turn and look again. With
``execute.look_around: [turn-left, turn-right+turn-right]`` it turns left and plans from
the new view; when that finds nothing either, it turns right twice (45 degrees right of
where it started) and plans once more. The search after a look plans for the goal as it
stands after the look (:class:`~affexp.execution.replanning.ProgressGoal`: an effect goal
counts the turn already made). ``execute.look_max_actions`` and ``execute.look_skip_undo``
turn down plans found after a look that are long or start by undoing it (the robot then
makes the next look): on the benchmark those were most of the plans on scenes with no
plan (docs/science.md, "Turning to look"). The looks are real actions: they run in the simulator,
the ground truth judges the whole execution, looks included, and the plan written to the
results starts with them.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from affexp.execution.executor import Executor, Replanner, StepRecord
from affexp.execution.replanning import ProgressGoal
from affexp.execution.settings import moves
from affexp.simulators.behaviours import expand, perform
from affexp.types import Plan, PlanStep

#: The monitor status of a look step (it was performed, not planned: nothing to monitor).
LOOK = "look"


@dataclass(frozen=True)
class LookAround:
    """What looking around did: the looks performed and the last search, from the last view."""

    steps: tuple[StepRecord, ...]
    start_entity: np.ndarray
    entity: np.ndarray          # perceived after the last look
    search: Plan                # the search from ``entity`` (found or not)
    stopped: str = ""           # physics went unstable during a look
    searches: tuple[Plan, ...] = ()   # one per look performed (the last is ``search``)

    @property
    def actions(self) -> list[str]:
        return [s.action for s in self.steps]

    @property
    def achieved(self) -> np.ndarray:
        """The effect of the looks: what the plan from the last view starts with."""
        return self.entity - self.start_entity

    def goal(self, goal: object) -> ProgressGoal:
        """``goal`` as seen from the last view (its effect terms count the looks' effect)."""
        return ProgressGoal(goal, self.achieved)  # type: ignore[arg-type]

    def replanner(self, replanner: Replanner) -> Replanner:
        """``replanner`` for an execution that starts after the looks."""
        achieved = self.achieved
        return lambda entity, since_look: replanner(entity, achieved + since_look)

    def to_dict(self) -> dict[str, object]:
        """The ``looks`` field of a results line."""
        return {"actions": self.actions, "searches": len(self.searches), "found": bool(self.search.found),
                "stopped": self.stopped}

    def plan(self, first: Plan, perceived: Sequence[np.ndarray]) -> Plan:
        """The plan as the results show it: the looks, then the search's plan.

        A look's step carries what was perceived (effect id -1: no class was predicted);
        nodes (in total and per depth) and seconds add up over the first search and every
        search after a look."""
        searches = (first, *self.searches)
        stats = dict(self.search.stats)
        stats["looks"] = len(self.steps)
        stats["searches"] = len(searches)
        stats["expanded_per_depth"] = _sum_per_depth(p.stats.get("expanded_per_depth", []) for p in searches)
        if not self.search.found:
            return dataclasses.replace(self.search, nodes_expanded=sum(p.nodes_expanded for p in searches),
                                       seconds=sum(p.seconds for p in searches), stats=stats)
        before = [self.start_entity, *perceived[:-1]]
        looks = tuple(PlanStep(s.action, -1, np.asarray(after), np.asarray(after) - np.asarray(b))
                      for s, b, after in zip(self.steps, before, perceived))
        total = self.achieved + (0.0 if self.search.total_effect is None else self.search.total_effect)
        return dataclasses.replace(self.search, steps=looks + self.search.steps, total_effect=total,
                                   nodes_expanded=sum(p.nodes_expanded for p in searches),
                                   seconds=sum(p.seconds for p in searches), stats=stats)


def _sum_per_depth(lists: Iterable[Sequence[int]]) -> list[int]:
    """Element-wise sum of per-depth node counts of different lengths."""
    return [sum(int(n) for n in depth) for depth in itertools.zip_longest(*lists, fillvalue=0)]


#: The turn that undoes each turn.
UNDO: dict[str, str] = {"turn-left": "turn-right", "turn-right": "turn-left"}


def acceptable(plan: Plan, look: str, max_actions: int | None = None, skip_undo: bool = False) -> bool:
    """Whether a plan found after ``look`` counts: at most ``max_actions`` atomic actions, and
    (``skip_undo``) not starting by undoing the look's last turn - that plan is one from the
    view already searched, with a turn there and back on top."""
    actions = expand(plan.actions)
    if max_actions is not None and len(actions) > max_actions:
        return False
    return not (skip_undo and actions and actions[0] == UNDO.get(expand([look])[-1]))


def look_around(executor: Executor, search: Callable[[np.ndarray, np.ndarray], Plan], start_entity: np.ndarray,
                looks: Sequence[str], max_actions: int | None = None, skip_undo: bool = False,
                may_move: Callable[[np.ndarray], bool] | None = None) -> tuple[LookAround, list[np.ndarray]]:
    """Perform ``looks`` one by one, searching after each (``search(entity, achieved)``),
    until a search finds an :func:`acceptable` plan; returns what happened and the entity
    perceived after each look. The looks stop before one that moves forward when
    ``may_move`` says no for the entity perceived then (the looks after it would look from
    where the move would have brought the robot)."""
    start_entity = np.asarray(start_entity, dtype=np.float64)
    entity, steps, perceived, searches = start_entity, [], [], []
    stopped = ""
    for k, action in enumerate(looks):
        if may_move is not None and moves(action) and not may_move(entity):
            break
        t = time.perf_counter()
        gt = perform(executor.simulator, action)
        steps.append(StepRecord(0, -(k + 1), action, -1, LOOK, gt, time.perf_counter() - t))
        if gt.unstable:
            stopped = f"physics unstable: {gt.unstable_reason or 'unknown reason'}"
            break
        entity = executor.perceive()
        perceived.append(entity)
        found = search(entity, entity - start_entity)
        if found.found and not acceptable(found, action, max_actions, skip_undo):
            found = dataclasses.replace(found, found=False, steps=(), total_effect=None, goal_distance=math.inf,
                                        stats={**found.stats, "turned_down": found.actions, "status": "no_plan",
                                               "message": f"the plan {' '.join(found.actions)} after {action} was "
                                                          "turned down (execute.look_max_actions, look_skip_undo)"})
        searches.append(found)
        if found.found:
            break
    last = searches[-1] if searches and not stopped else Plan(False)
    return LookAround(tuple(steps), start_entity, entity, last, stopped, tuple(searches)), perceived


def replay_looks(executor: Executor, looked: LookAround) -> np.ndarray:
    """Perform the same looks again after a reset (the replanning run): the entity after them."""
    for step in looked.steps:
        perform(executor.simulator, step.action)
    return executor.perceive()
