"""Checking a plan against the robot's experience: would it have worked in the situations most
like this one? (``planner.min_agreement``, ``planner.rollouts``)

Forward chaining rests on one prediction per step: the classifier's effect class and, with
``effect_predictor=neighbors``, the effect of the most similar instance of that class. When
the robot's experience from similar situations is mixed, that single prediction can be the
rare outcome. Measured on the thesis-size DART data: turning in a view that shows nothing
sometimes brought an object into sight (it stood beside the robot, outside the scanner's
field of view), so "turn right, and something is close in front" is a real effect of an
empty-looking view - and it became the plan in 15 of 20 scenes where nothing was within
reach.

:class:`NeighborRollouts` replays a plan ``rollouts`` times from the start entity. Rollout
``j`` predicts every step with the real effect of the ``j``-th most similar training instance
of the step's action - among all of the action's instances, whatever their effect class
(:meth:`~affexp.learning.model.AffordanceModel.predict_action_ranked`). The plan's
*agreement* is the share of rollouts whose final entity satisfies the goal. A satisfied
node whose plan agrees less than ``min_agreement`` is not a plan: the search goes on, and
the node is still expanded, so a longer plan through it can be found.

``max_plans_checked`` bounds how long the search goes on. Every plan checked is one more
chance that a plan which does not work agrees by luck (three of five replays), and the
search keeps trying: with eight actions it checked up to 2 817 plans in one search, and the
plans it found that late were mostly wrong. Measured on the development set (seed 2027,
the model of ``method=affexp``, seed 0): the plans that reached their goal had been found
after a median of 1 check, 3 of 128 after more than 64; the plans on scenes where no plan
exists after 10-600 checks, and 6 of the 12 approach plans that missed after more than 64.
With the budget spent and no plan agreeing, the search ends with no plan.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from affexp.errors import ConfigError
from affexp.planning.goals import Goal

#: Plans replayed at once (``chunk x rollouts`` full entity vectors in memory: 16 x 5 x 35 103
#: floats = 22 MB at thesis size).
CHUNK = 16


def check_agreement(min_agreement: Any, rollouts: Any, strategy: str, max_plans_checked: Any = None) -> None:
    """One-line config errors for the plan check's planner parameters."""
    if min_agreement is not None and (isinstance(min_agreement, bool) or not isinstance(min_agreement, (int, float))
                                      or not 0.0 <= float(min_agreement) <= 1.0):
        raise ConfigError(f"planner {strategy!r} min_agreement must be null or a number in [0, 1], "
                          f"got {min_agreement!r}")
    if isinstance(rollouts, bool) or not isinstance(rollouts, int) or rollouts < 1:
        raise ConfigError(f"planner {strategy!r} rollouts must be an integer >= 1, got {rollouts!r}")
    if max_plans_checked is not None and (isinstance(max_plans_checked, bool) or not isinstance(max_plans_checked, int)
                                          or max_plans_checked < 1):
        raise ConfigError(f"planner {strategy!r} max_plans_checked must be null or an integer >= 1, "
                          f"got {max_plans_checked!r}")


class NeighborRollouts:
    """Agreement of plans from ``entity`` towards ``goal`` (both over full feature vectors).

    ``model`` must have ``predict_action_ranked`` (an :class:`~affexp.learning.model.AffordanceModel`
    whose effect predictor keeps its instances); ``checked``/``rejected`` count the plans seen.
    ``max_plans_checked`` (None: no limit) is the most plans checked: those after it are turned
    down unchecked (counted in ``unchecked``) and :attr:`spent` says so.
    """

    def __init__(self, model: Any, entity: np.ndarray, goal: Goal, rollouts: int, min_agreement: float,
                 max_plans_checked: int | None = None):
        if not callable(getattr(model, "predict_action_ranked", None)):
            raise ConfigError("planner.min_agreement replays plans with the most similar training instances, "
                              "which this model cannot give (it has no predict_action_ranked); set "
                              "planner.min_agreement=null")
        self.model, self.goal = model, goal
        self.entity = np.asarray(entity, dtype=np.float64)
        self.rollouts, self.min_agreement = int(rollouts), float(min_agreement)
        self.max_plans_checked = None if max_plans_checked is None else int(max_plans_checked)
        self.checked = self.rejected = self.unchecked = 0

    def agreement(self, plans: Sequence[Sequence[str]]) -> np.ndarray:
        """``(len(plans),)``: the share of rollouts of each plan that end satisfying the goal."""
        out = np.zeros(len(plans))
        for lo in range(0, len(plans), CHUNK):
            out[lo:lo + CHUNK] = self._chunk([tuple(p) for p in plans[lo:lo + CHUNK]])
        return out

    def _chunk(self, plans: list[tuple[str, ...]]) -> np.ndarray:
        k = self.rollouts
        states = np.repeat(self.entity[None, :], len(plans) * k, axis=0)
        ranks = np.tile(np.arange(k), len(plans))
        last_ids = np.zeros(len(states), dtype=np.int64)

        def rows(selected: list[int]) -> np.ndarray:
            return (np.asarray(selected, dtype=np.int64)[:, None] * k + np.arange(k)).reshape(-1)

        for t in range(max((len(p) for p in plans), default=0)):
            for action in sorted({p[t] for p in plans if len(p) > t}):
                r = rows([i for i, p in enumerate(plans) if len(p) > t and p[t] == action])
                ids, eff = self.model.predict_action_ranked(action, states[r], ranks[r])
                states[r] += eff
                last_ids[r] = ids
        share = np.zeros(len(plans))
        for action in sorted({p[-1] for p in plans if p}):
            chosen = [i for i, p in enumerate(plans) if p and p[-1] == action]
            r = rows(chosen)
            sat = self.goal.satisfied(states[r], states[r] - self.entity, action, last_ids[r])
            share[chosen] = np.asarray(sat, dtype=np.float64).reshape(len(chosen), k).mean(axis=1)
        return share

    def accept(self, plans: Sequence[Sequence[str]], turned_down: np.ndarray | None = None) -> np.ndarray:
        """``(len(plans),)`` bools: the plans that agree at least ``min_agreement`` (in order, as
        long as the budget of checks lasts; the rest are turned down unchecked). Plans flagged in
        ``turned_down`` (``planner.min_last_change``) are turned down without a replay but count
        as checked."""
        room = len(plans) if self.max_plans_checked is None else max(0, self.max_plans_checked - self.checked)
        ok = np.zeros(len(plans), dtype=bool)
        n = min(room, len(plans))
        if n:
            keep = np.ones(n, dtype=bool) if turned_down is None else ~np.asarray(turned_down[:n], dtype=bool)
            rows = np.flatnonzero(keep)
            if rows.size:
                ok[rows] = self.agreement([plans[i] for i in rows]) >= self.min_agreement - 1e-12
        self.checked += n
        self.rejected += int(n - ok[:n].sum())
        self.unchecked += len(plans) - n
        return ok

    @property
    def spent(self) -> bool:
        """The budget of checks is used up: no later plan will be accepted."""
        return self.max_plans_checked is not None and self.checked >= self.max_plans_checked

    def gave_up(self) -> str:
        """The one-line reason a search that spent its checks ends without a plan."""
        return (f"no plan: the first {self.checked} plans that reach the goal in prediction all disagree with "
                f"the most similar training instances (planner.max_plans_checked={self.max_plans_checked}; "
                f"null checks on to max_depth)")

    def describe(self) -> dict[str, Any]:
        return {"rollouts": self.rollouts, "min_agreement": self.min_agreement,
                "max_plans_checked": self.max_plans_checked, "plans_checked": self.checked,
                "plans_rejected": self.rejected, "plans_unchecked": self.unchecked, "spent": self.spent}
