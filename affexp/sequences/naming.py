"""How an action sequence is named: as a behaviour, and as a macro the planner can use.

A sequence's *behaviour name* is its atomic actions joined by ``+``
(``turn-left+move-forward+turn-right``); it is what a sequence dataset stores in its
``actions`` column, exactly where an atomic dataset stores ``move-forward``. A learned
sequence offered to the planner as one more action is called ``macro:<behaviour name>``,
so that a plan, a table or a figure never confuses it with the atomic actions it expands to.
"""

from __future__ import annotations

from collections.abc import Sequence

from affexp.errors import ConfigError

SEPARATOR = "+"
MACRO_PREFIX = "macro:"


def behaviour_name(actions: Sequence[str] | str) -> str:
    """``["turn-left", "move-forward"]`` -> ``"turn-left+move-forward"``; a name (or macro name) is
    returned as its plain behaviour name, and a sequence behaviour in the list as its actions
    (``["turn-left+move-forward", "lift"]`` -> ``"turn-left+move-forward+lift"``)."""
    if isinstance(actions, str):
        return SEPARATOR.join(parse_behaviour(actions))
    actions = [str(a) for a in actions]
    if not actions:
        raise ConfigError("an action sequence needs at least one action; an empty plan has no behaviour name")
    bad = [a for a in actions if not a or a.startswith(MACRO_PREFIX)]
    if bad:
        raise ConfigError(f"action names in a sequence must be actions or sequence behaviours (no '{MACRO_PREFIX}'), "
                          f"got {bad}; expand macros first")
    # a sequence behaviour in a sequence (collect.sampler.sequences) stands for its actions
    return SEPARATOR.join(p for a in actions for p in parse_behaviour(a))


def parse_behaviour(name: str) -> tuple[str, ...]:
    """``"turn-left+move-forward"`` -> ``("turn-left", "move-forward")``."""
    name = str(name)
    if name.startswith(MACRO_PREFIX):
        name = name[len(MACRO_PREFIX):]
    parts = tuple(name.split(SEPARATOR))
    if not name or any(not p for p in parts):
        raise ConfigError(f"{name!r} is not a behaviour name; it must be actions joined by '{SEPARATOR}'")
    return parts


def macro_name(actions: Sequence[str] | str) -> str:
    """``macro:turn-left+move-forward`` for that sequence (or its behaviour name)."""
    return MACRO_PREFIX + behaviour_name(actions)


def is_macro(action: str) -> bool:
    return str(action).startswith(MACRO_PREFIX)
