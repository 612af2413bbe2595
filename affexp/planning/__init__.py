"""Planning with learned affordances (thesis chapter 7).

:class:`Goal` says what a plan must achieve; a search strategy (``planner=bfs`` or
``planner=best_first``, see :mod:`affexp.planning.bfs` and :mod:`affexp.planning.best_first`)
chains the model's predictions forward from the start entity until a plan satisfies it.
"""

from affexp.planning.bounds import StepBounds, step_bounds
from affexp.planning.goals import EffectId, Goal, Term

__all__ = ["EffectId", "Goal", "StepBounds", "Term", "step_bounds"]
