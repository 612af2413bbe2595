"""Sequence behaviours: a fixed sequence of atomic actions tried, learned and planned with as one action.

Thesis 4.3: "a sequence of actions ... may be stored by the agent as a new behavior with its
own entity and effect". A *sequence behaviour* is named by its atomic actions joined by
``+`` (``turn-left+move-forward``, :mod:`affexp.sequences.naming`). When the collection tries
one in a setting (``collect.sampler.sequences``), the robot runs its actions one after the
other and perceives once at the end, so the relation instance is (entity, behaviour, effect
of the whole sequence) and the behaviour is learned exactly like an atomic action. The
planner then predicts the sequence's effect from the entity it starts in, in one step,
instead of chaining one prediction on another.

:func:`perform` is how every stage runs an action on a simulator: an atomic action is passed
on; a sequence runs its actions in order and stops at the first unstable one.
"""

from __future__ import annotations

from collections.abc import Iterable

from affexp.errors import ConfigError
from affexp.protocols import Simulator
from affexp.sequences.naming import SEPARATOR, parse_behaviour
from affexp.types import ACTIONS, GroundTruth


def atomic(action: str) -> tuple[str, ...]:
    """``"turn-left+move-forward"`` -> ``("turn-left", "move-forward")``; an atomic action -> itself."""
    return parse_behaviour(action)


def expand(actions: Iterable[str]) -> list[str]:
    """A plan's actions with every sequence behaviour replaced by its atomic actions."""
    return [a for action in actions for a in atomic(action)]


def perform(sim: Simulator, action: str) -> GroundTruth:
    """Run ``action`` (atomic, or a sequence behaviour) on ``sim``; the ground truth after it
    (for a sequence: after its last action, or after the first one that went unstable)."""
    gt = None
    for a in atomic(action):
        gt = sim.act(a)
        if gt.unstable:
            break
    assert gt is not None  # parse_behaviour never returns an empty sequence
    return gt


def check_sequences(names: Iterable[str], where: str, allowed: tuple[str, ...] = ACTIONS) -> tuple[str, ...]:
    """The sequence behaviour names of a config, checked: each of at least two of the
    ``allowed`` actions, no duplicates."""
    if isinstance(names, str):
        raise ConfigError(f"{where} must be a list of sequences such as [turn-left+move-forward], got {names!r}")
    out: list[str] = []
    for name in names:
        parts = parse_behaviour(str(name))
        bad = [p for p in parts if p not in allowed]
        if bad or len(parts) < 2:
            raise ConfigError(f"{where}: {name!r} must be two or more of {', '.join(allowed)} joined by "
                              f"'{SEPARATOR}' (e.g. turn-left+move-forward)")
        if str(name) in out:
            raise ConfigError(f"{where} lists {name!r} twice")
        out.append(str(name))
    return tuple(out)
