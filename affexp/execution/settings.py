"""The execute stage's settings (``cfg.execute``), checked once with one-line errors."""

from __future__ import annotations

import fnmatch
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from affexp.errors import ConfigError
from affexp.execution.monitor import MODES
from affexp.sequences.naming import SEPARATOR


@dataclass(frozen=True)
class ExecuteSettings:
    """See ``conf/execute/default.yaml`` for what each value means and why it is the default."""

    scenarios: str = "sample_plans"
    #: Only the scenarios whose name matches one of these patterns (fnmatch); empty: all.
    select: tuple[str, ...] = ()
    monitor: str = "next"
    #: One slack for every goal, or a slack per goal name (goals not named: 0).
    monitor_slack: float | Mapping[str, float] = 0.0
    replan: bool = False
    max_replans: int = 2
    #: Turns to make, one by one, while no plan is found (affexp/execution/looking.py).
    look_around: tuple[str, ...] = ()
    #: A plan found after a look counts only with at most this many atomic actions (None: any).
    look_max_actions: int | None = None
    #: ... and only if it does not start by undoing the last look's turn.
    look_skip_undo: bool = False
    #: The goals for which a look may move forward (None: every goal); others stop before such a look.
    look_forward_goals: tuple[str, ...] | None = None
    #: Looks made for the goals named here instead of ``look_around`` (and not cut by
    #: ``look_forward_goals``).
    goal_looks: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: A look that moves forward is made only while the rope's tension is at most this many
    #: newtons (a load hangs 10 cm ahead and pushes what it meets); None: whatever it carries.
    look_forward_max_tension: float | None = None
    record: bool = True
    generators: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @classmethod
    def from_config(cls, node: Mapping[str, Any] | None) -> "ExecuteSettings":
        d = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node or {})
        known = set(cls.__dataclass_fields__)
        extra = set(d) - known
        if extra:
            raise ConfigError(f"unknown execute key(s) {sorted(extra)}; known: {sorted(known)}")
        for key in ("look_around", "select", "look_forward_goals"):
            if isinstance(d.get(key), (list, tuple)):
                d[key] = tuple(str(a) for a in d[key])
            elif isinstance(d.get(key), str) and key != "look_around":
                d[key] = (d[key],)
        looks = d.get("goal_looks") or {}
        if not isinstance(looks, Mapping) or not all(isinstance(v, (list, tuple)) for v in looks.values()):
            raise ConfigError(f"execute.goal_looks must map goal names to lists of looks, e.g. "
                              f"execute.goal_looks='{{stack: [lift, turn-left]}}', got {looks!r}")
        d["goal_looks"] = {str(g): tuple(str(a) for a in v) for g, v in looks.items()}
        s = cls(**d)
        if not isinstance(s.scenarios, str) or not s.scenarios:
            raise ConfigError(f"execute.scenarios must be a file name, a path or a generator name, got {s.scenarios!r}")
        if s.monitor not in MODES:
            raise ConfigError(f"execute.monitor must be one of {', '.join(MODES)}, got {s.monitor!r}")
        slacks = s.monitor_slack.items() if isinstance(s.monitor_slack, Mapping) else [(None, s.monitor_slack)]
        for goal, slack in slacks:
            if isinstance(slack, bool) or not isinstance(slack, (int, float)) or slack < 0:
                where = "execute.monitor_slack" + (f".{goal}" if goal is not None else "")
                raise ConfigError(f"{where} must be a number >= 0 (goal scales) or a mapping from goal names "
                                  f"to such numbers, got {slack!r}")
        for key in ("replan", "record", "look_skip_undo"):
            if not isinstance(getattr(s, key), bool):
                raise ConfigError(f"execute.{key} must be true or false, got {getattr(s, key)!r}")
        if isinstance(s.max_replans, bool) or not isinstance(s.max_replans, int) or s.max_replans < 0:
            raise ConfigError(f"execute.max_replans must be an integer >= 0, got {s.max_replans!r}")
        if not isinstance(s.select, tuple) or not all(s.select):
            raise ConfigError(f"execute.select must be a list of scenario names or patterns, e.g. "
                              f"execute.select='[lift/pos-*,stack/neg-003]', got {s.select!r}")
        _check_looks(s.look_around)
        for goal, looks in s.goal_looks.items():
            _check_looks(looks, f"execute.goal_looks.{goal}")
        if s.look_forward_goals is not None and not (isinstance(s.look_forward_goals, tuple)
                                                     and all(s.look_forward_goals)):
            raise ConfigError(f"execute.look_forward_goals must be a list of goal names or null (every goal), "
                              f"got {s.look_forward_goals!r}")
        t = s.look_forward_max_tension
        if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or t < 0):
            raise ConfigError(f"execute.look_forward_max_tension must be a number >= 0 (newtons) or null "
                              f"(move to look whatever the crane carries), got {t!r}")
        m = s.look_max_actions
        if m is not None and (isinstance(m, bool) or not isinstance(m, int) or m < 1):
            raise ConfigError(f"execute.look_max_actions must be an integer >= 1 or null (no limit), got {m!r}")
        if not isinstance(s.generators, Mapping):
            raise ConfigError("execute.generators must map generator names to their parameters")
        return s

    def check_goal_names(self, goals: list[str]) -> None:
        """Settings given per goal name goals that exist (a typo would silently mean 0, or no look)."""
        named = {"monitor_slack": self.monitor_slack if isinstance(self.monitor_slack, Mapping) else (),
                 "look_forward_goals": self.look_forward_goals or (), "goal_looks": self.goal_looks}
        for key, names in named.items():
            unknown = sorted(set(names) - set(goals))
            if unknown:
                raise ConfigError(f"execute.{key} names unknown goal(s) {unknown}; "
                                  f"available goals: {', '.join(sorted(set(goals)))}")

    def looks_for(self, goal: str) -> tuple[str, ...]:
        """The looks made for ``goal``: ``look_around``, or, when ``look_forward_goals`` does
        not name the goal, the looks before the first that moves forward (those after it
        look from where the move would have brought the robot); ``goal_looks``' own looks for
        the goals it names."""
        if goal in self.goal_looks:
            return self.goal_looks[goal]
        if self.look_forward_goals is None or goal in self.look_forward_goals:
            return self.look_around
        first_move = next((i for i, look in enumerate(self.look_around) if moves(look)), len(self.look_around))
        return self.look_around[:first_move]

    def may_move(self, layout: Any) -> Callable[[np.ndarray], bool] | None:
        """Whether a look may move forward from what is perceived (``look_forward_max_tension``,
        read off the rope's tension in the model's feature ``layout``); None: always."""
        limit = self.look_forward_max_tension
        if limit is None:
            return None
        try:
            i = int(layout.indices(TENSION)[0])
        except ConfigError as exc:
            raise ConfigError(f"execute.look_forward_max_tension reads {TENSION}, which the model's features "
                              f"lack ({exc}); set execute.look_forward_max_tension=null") from None
        return lambda entity: bool(np.asarray(entity)[i] <= limit)


#: The feature ``look_forward_max_tension`` reads: the load on the magnet, newtons.
TENSION = "crane.tension"


def moves(look: str) -> bool:
    """Whether a look (an action or several joined by '+') moves the robot forward."""
    return "move-forward" in look.split(SEPARATOR)

#: What a look may be made of: turning in place, moving on to look from further ahead, or
#: taking up what is under the magnet (a stack needs a box on the crane: the thesis' figure
#: 7.3 b lifts the box in front before it turns to the other).
LOOK_ACTIONS: tuple[str, ...] = ("turn-left", "turn-right", "move-forward", "lift")


def _check_looks(looks: Any, key: str = "execute.look_around") -> None:
    example = "e.g. execute.look_around=[turn-left,turn-right+turn-right]"
    if not isinstance(looks, tuple):
        raise ConfigError(f"{key} must be a list of looks ({example}), got {looks!r}")
    for look in looks:
        if any(a not in LOOK_ACTIONS for a in look.split(SEPARATOR)):
            raise ConfigError(f"{key}: {look!r} is not a look; a look is {', '.join(LOOK_ACTIONS)}, "
                              f"or several joined by '{SEPARATOR}' ({example})")


def selected(names: list[str], patterns: tuple[str, ...]) -> list[int]:
    """The indices of the scenarios ``execute.select`` keeps (all when it is empty); a
    pattern that matches no scenario is an error naming some that exist."""
    if not patterns:
        return list(range(len(names)))
    unmatched = [p for p in patterns if not any(fnmatch.fnmatchcase(n, p) for n in names)]
    if unmatched:
        shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
        raise ConfigError(f"execute.select: {', '.join(map(repr, unmatched))} matches no scenario; "
                          f"the {len(names)} scenarios are named like {shown}")
    return [i for i, n in enumerate(names) if any(fnmatch.fnmatchcase(n, p) for p in patterns)]
