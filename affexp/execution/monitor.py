"""Execution monitoring (thesis section 7.4.2).

Two entities are "the same" to the robot when its actions predict the same effects on
them. So after each executed action the monitor predicts, on what the robot now
perceives, the effect of the *next planned* action and compares its effect id with the
one predicted for that step at planning time (``mode="next"``, the thesis' method). The
stricter ``mode="all"`` compares the predictions of *every* action on the perceived entity
with their predictions on the entity the planner expected at that point (computed here
once from the plan's estimated entities), and so also checks the state after the last
step. Any difference is a :class:`Detection`: the plan has left the predicted course.

Effect ids are a coarse test: an action has many classes that differ only in where an
object shows (move-forward: ~14 "free move" classes at thesis size), so an id changes
while the plan is fine, and stays the same while the goal slips away. ``mode="goal"``
(not in the thesis) compares predicted and observed states *in the features the goal
reads* (:meth:`~affexp.planning.goals.Goal.deviation`): after each step, if what is
perceived differs from what the plan predicted for that point by more than a goal term's
tolerance, it predicts the rest of the plan from what is perceived - the model's effects of
the remaining actions added to the effect achieved so far - and detects a failure when the
goal would then no longer hold at the end. A deviation the goal does not care about, or a
model that merely changed its mind about an unchanged state, is no failure. After the last
step it tests the goal on what is perceived. In both tests the goal may be missed by
``slack`` (in the goal's scales, see :meth:`~affexp.planning.goals.Goal.distance`; an
effect id the goal asks for must always match): a goal's feature bounds are drawn tighter
than the physical success they stand for (approach: -15 cm in the closest range, where an
object at the ground truth's 35 cm limit reads -11 to -14 cm; advance: 2.25 deg of heading,
where the ground truth allows 10 deg), so a strict test raised alarms on plans that had
reached their goal. The same slack holds before the last step, where the test is on the
rest of the plan predicted from what is perceived: an end the monitor would accept after
the last step is no failure when it is only predicted either. The detection
names the step after which the plan stopped reaching the goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.protocols import Predictor
from affexp.types import Plan

MODES: tuple[str, ...] = ("next", "all", "goal")


@dataclass(frozen=True)
class Detection:
    """A detected failure: after ``after_step`` the prediction for ``action`` changed.

    ``plan_index`` is 0 for the original plan and ``k`` for the ``k``-th replan; steps
    count from 0 within that plan. ``planned`` and ``observed`` are the effect ids
    predicted at planning time and now.
    """

    plan_index: int
    after_step: int
    action: str
    planned: int
    observed: int

    def to_dict(self) -> dict[str, Any]:
        return {"plan_index": self.plan_index, "after_step": self.after_step, "action": self.action,
                "planned": self.planned, "observed": self.observed}


class Monitor:
    """Checks one plan's execution; ``check(k, entity)`` after the plan's ``k``-th step.

    ``goal`` (a :class:`~affexp.planning.goals.Goal`, needed by ``mode="goal"``) is judged
    on effects measured from ``origin`` (the entity where the goal's effect is counted
    from; default ``start_entity``). ``slack`` is how far (in the goal's scales) the end of
    the plan - perceived after the last step, predicted from what is perceived before it -
    may miss the goal's terms before ``mode="goal"`` detects a failure; a goal's effect id
    that does not match is a failure whatever the slack.
    """

    def __init__(self, model: Predictor, plan: Plan, start_entity: np.ndarray, mode: str = "next",
                 plan_index: int = 0, goal: Any = None, origin: np.ndarray | None = None,
                 slack: float = 0.0):
        if mode not in MODES:
            raise ConfigError(f"execute.monitor must be one of {', '.join(MODES)}, got {mode!r}")
        if mode == "goal" and goal is None:
            raise ConfigError("execute.monitor=goal needs the plan's goal")
        self.model = model
        self.plan = plan
        self.mode = mode
        self.plan_index = plan_index
        self.goal = goal
        self.slack = float(slack)
        self.origin = np.asarray(start_entity if origin is None else origin, dtype=np.float64)
        self.expected = self._expected(np.asarray(start_entity)) if mode != "goal" else []

    def _expected(self, start: np.ndarray) -> list[dict[str, int]]:
        """Per planned state ``k`` (before step ``k``; ``k = n`` is the end), action -> effect id."""
        steps = self.plan.steps
        if self.mode == "next":
            return [{s.action: int(s.effect_id)} for s in steps] + [{}]
        entities = np.stack([start] + [np.asarray(s.predicted_entity) for s in steps])
        ids = {a: self.model.predict_action(a, entities)[0] for a in self.model.actions}
        return [{a: int(ids[a][k]) for a in self.model.actions} for k in range(len(steps) + 1)]

    def _goal_holds(self, after_step: int, entity: np.ndarray) -> bool:
        """Whether the rest of the plan, predicted from ``entity``, still ends in the goal
        (its terms missed by at most ``slack`` scales, its effect id matched)."""
        e = np.asarray(entity, dtype=np.float64)[None, :]
        for step in self.plan.steps[after_step + 1:]:
            _, eff = self.model.predict_action(step.action, e)
            e = e + np.asarray(eff, dtype=np.float64)
        last = self.plan.steps[-1] if after_step + 1 < len(self.plan.steps) else self.plan.steps[after_step]
        ids = self.model.predict_action(last.action, e)[0] if self.goal.effect_id is not None else None
        if not self.goal.id_matches(1, last.action, ids)[0]:
            return False
        # distance counts 1 for an unmatched id; matched here, it is the terms' miss alone
        return bool(self.goal.distance(e, e - self.origin, last.action, ids)[0] <= self.slack)

    def _deviates(self, after_step: int, entity: np.ndarray) -> bool:
        """Whether ``entity`` differs from the plan's prediction for that point, in the goal's terms."""
        planned = np.asarray(self.plan.steps[after_step].predicted_entity, dtype=np.float64)[None, :]
        seen = np.asarray(entity, dtype=np.float64)[None, :]
        return bool(self.goal.deviation(seen, seen - self.origin, planned, planned - self.origin)[0] > 1.0)

    def check(self, after_step: int, entity: np.ndarray) -> list[Detection]:
        """Compare predictions on ``entity``, perceived after step ``after_step``, with the plan's."""
        if self.mode == "goal":
            last = after_step + 1 >= len(self.plan.steps)
            if not last and not self._deviates(after_step, entity):
                return []
            if self._goal_holds(after_step, entity):
                return []
            nxt = self.plan.steps[after_step + 1].action if after_step + 1 < len(self.plan.steps) else "(end)"
            return [Detection(self.plan_index, after_step, nxt, -1, -1)]
        expected = self.expected[after_step + 1]
        out = []
        batch = np.asarray(entity)[None, :]
        for action, planned in expected.items():
            observed = int(self.model.predict_action(action, batch)[0][0])
            if observed != planned:
                out.append(Detection(self.plan_index, after_step, action, planned, observed))
        return out
