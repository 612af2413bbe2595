"""Execution monitoring by affordances (thesis section 7.4.2).

Two entities are "the same" to the robot when its actions predict the same effects on
them. So after each executed action the monitor predicts, on what the robot now
perceives, the effect of the *next planned* action and compares its effect id with the
one predicted for that step at planning time (``mode="next"``, the thesis' method). The
stricter ``mode="all"`` compares the predictions of *every* action on the perceived entity
with their predictions on the entity the planner expected at that point (computed here
once from the plan's estimated entities), and so also checks the state after the last
step. Any difference is a :class:`Detection`: the plan has left the predicted course.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.protocols import Predictor
from affexp.types import Plan

MODES: tuple[str, ...] = ("next", "all")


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
    """Checks one plan's execution; ``check(k, entity)`` after the plan's ``k``-th step."""

    def __init__(self, model: Predictor, plan: Plan, start_entity: np.ndarray, mode: str = "next",
                 plan_index: int = 0):
        if mode not in MODES:
            raise ConfigError(f"execute.monitor must be one of {', '.join(MODES)}, got {mode!r}")
        self.model = model
        self.plan = plan
        self.mode = mode
        self.plan_index = plan_index
        self.expected = self._expected(np.asarray(start_entity))

    def _expected(self, start: np.ndarray) -> list[dict[str, int]]:
        """Per planned state ``k`` (before step ``k``; ``k = n`` is the end), action -> effect id."""
        steps = self.plan.steps
        if self.mode == "next":
            return [{s.action: int(s.effect_id)} for s in steps] + [{}]
        entities = np.stack([start] + [np.asarray(s.predicted_entity) for s in steps])
        ids = {a: self.model.predict_action(a, entities)[0] for a in self.model.actions}
        return [{a: int(ids[a][k]) for a in self.model.actions} for k in range(len(steps) + 1)]

    def check(self, after_step: int, entity: np.ndarray) -> list[Detection]:
        """Compare predictions on ``entity``, perceived after step ``after_step``, with the plan's."""
        expected = self.expected[after_step + 1]
        out = []
        batch = np.asarray(entity)[None, :]
        for action, planned in expected.items():
            observed = int(self.model.predict_action(action, batch)[0][0])
            if observed != planned:
                out.append(Detection(self.plan_index, after_step, action, planned, observed))
        return out
