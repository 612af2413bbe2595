"""planner.prefer_sequences: with sequence behaviours, a plan takes the sequence as early as it can."""

from __future__ import annotations

import numpy as np
import pytest

from affexp import registry
from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.planning.canonical import redundant_steps, reversals
from affexp.planning.goals import Goal

LAYOUT = FeatureLayout([
    Block("scan.mean", "scanner", (1, 2), 8.0),
    Block("encoder.translation", "encoders", (), 1.6),
    Block("encoder.rotation", "encoders", (), 3.2),
])
T, R = LAYOUT.index("encoder.translation"), LAYOUT.index("encoder.rotation")
ACTIONS = ("move-forward", "turn-left", "turn-right", "lift", "drop",
           "move-forward+move-forward", "turn-left+move-forward")
ADVANCE = {"name": "advance", "effect": [{"feature": "encoder.translation", "target": 1.2, "tolerance": 0.05},
                                         {"feature": "encoder.rotation", "target": 0.0, "tolerance": 0.1}]}


class MovesPredictor:
    """Known effects: a move advances 0.4 m, a turn rotates 0.785 rad, a sequence both of its parts."""

    actions = ACTIONS
    layout = LAYOUT

    def predict_action(self, action, entities):
        e = np.atleast_2d(entities)
        effects = np.zeros(e.shape)
        for part in action.split("+"):
            if part == "move-forward":
                effects[:, T] += 0.4
            elif part in ("turn-left", "turn-right"):
                effects[:, R] += 0.785 if part == "turn-left" else -0.785
        return np.zeros(len(e), dtype=np.int64), effects


def test_a_step_is_redundant_when_it_starts_a_sequence_with_the_atomic_step_before_it() -> None:
    table = redundant_steps(ACTIONS)
    skipped = {ACTIONS[p] if p < len(ACTIONS) else "start": [ACTIONS[a] for a in np.flatnonzero(row)]
               for p, row in enumerate(table)}
    assert skipped["move-forward"] == ["move-forward", "move-forward+move-forward"]
    assert skipped["turn-left"] == ["move-forward", "move-forward+move-forward"]
    assert skipped["turn-right"] == skipped["lift"] == skipped["start"] == []
    assert skipped["move-forward+move-forward"] == skipped["turn-left+move-forward"] == []   # only atomic steps join
    assert redundant_steps(ACTIONS[:5]) is None
    assert redundant_steps(ACTIONS[:5] + ("macro:move-forward+move-forward",)) is None


@pytest.mark.parametrize("strategy", ["bfs", "best_first"])
def test_three_moves_take_the_learned_pair_first(strategy: str) -> None:
    goal = Goal.from_config(ADVANCE, LAYOUT)
    start = np.zeros(LAYOUT.n_features)
    every_order = registry.build("planner", {"name": strategy})
    preferred = registry.build("planner", {"name": strategy, "prefer_sequences": True})
    plain, canonical = every_order.plan(MovesPredictor(), start, goal), preferred.plan(MovesPredictor(), start, goal)
    assert plain.actions == ["move-forward", "move-forward+move-forward"]
    assert canonical.actions == ["move-forward+move-forward", "move-forward"]
    np.testing.assert_allclose(canonical.total_effect[T], 1.2)
    assert canonical.nodes_expanded <= plain.nodes_expanded


def test_a_list_prefers_only_the_listed_sequences() -> None:
    table = redundant_steps(ACTIONS, sequences=["move-forward+move-forward"])
    skipped = {ACTIONS[p] if p < len(ACTIONS) else "start": [ACTIONS[a] for a in np.flatnonzero(row)]
               for p, row in enumerate(table)}
    assert skipped["move-forward"] == ["move-forward", "move-forward+move-forward"]
    assert skipped["turn-left"] == []              # turn-left+move-forward is not listed: "turn-left move-forward" stays
    assert redundant_steps(ACTIONS, sequences=[]) is None


def test_a_listed_sequence_plans_like_true_for_that_sequence() -> None:
    goal = Goal.from_config(ADVANCE, LAYOUT)
    listed = registry.build("planner", {"name": "bfs", "prefer_sequences": ["move-forward+move-forward"]})
    assert listed.plan(MovesPredictor(), np.zeros(LAYOUT.n_features), goal).actions == \
        ["move-forward+move-forward", "move-forward"]


def test_a_bad_value_fails_in_one_line() -> None:
    with pytest.raises(ConfigError, match="prefer_sequences must be true, false or a list of sequence behaviours"):
        registry.build("planner", {"name": "bfs", "prefer_sequences": "yes"})



def test_a_listed_sequence_the_model_lacks_changes_nothing() -> None:
    goal = Goal.from_config(ADVANCE, LAYOUT)
    unknown = registry.build("planner", {"name": "bfs", "prefer_sequences": ["turn-right+move-forward"]})
    plain = registry.build("planner", {"name": "bfs"})
    start = np.zeros(LAYOUT.n_features)
    assert unknown.plan(MovesPredictor(), start, goal).actions == plain.plan(MovesPredictor(), start, goal).actions
    assert redundant_steps(ACTIONS[:5], sequences=["move-forward+move-forward"]) is None


class ForgetfulPredictor:
    """A box 0.5 m ahead blocks move-forward; a turn takes it out of the predicted view, and
    turning back does not bring it back (a predicted view keeps no memory of what left it)."""

    actions = ("move-forward", "turn-left", "turn-right", "lift", "drop")
    layout = LAYOUT
    AHEAD = LAYOUT.index("scan.mean[0,0]")

    def predict_action(self, action, entities):
        e = np.atleast_2d(entities)
        effects = np.zeros(e.shape)
        if action == "move-forward":
            effects[:, T] = np.where(e[:, self.AHEAD] < 1.0, 0.0, 0.4)
        elif action in ("turn-left", "turn-right"):
            effects[:, R] = 0.785 if action == "turn-left" else -0.785
            effects[:, self.AHEAD] = 8.0 - e[:, self.AHEAD]
        return np.zeros(len(e), dtype=np.int64), effects

    def mean_effect(self, action):
        out = np.zeros(LAYOUT.n_features)
        out[T] = 0.4 if action == "move-forward" else 0.0
        out[R] = {"turn-left": 0.785, "turn-right": -0.785}.get(action, 0.0)
        return out


#: One move's worth of advance, heading kept: with a box ahead, only a detour reaches it.
ONE_MOVE = {"name": "advance", "effect": [
    {"feature": "encoder.translation", "target": 0.4, "tolerance": 0.05},
    {"feature": "encoder.rotation", "target": 0.0, "tolerance": 0.1}]}
CANCEL = {("turn-left", "turn-right"), ("turn-right", "turn-left")}


def box_ahead() -> np.ndarray:
    start = np.zeros(LAYOUT.n_features)
    start[ForgetfulPredictor.AHEAD] = 0.5
    return start


def every_plan(predictor, **params):
    """The best plan and every plan of up to three steps (bfs, mode all) from :func:`box_ahead`."""
    plan = registry.build("planner", {"name": "bfs", "mode": "all", "max_depth": 3, **params}).plan(
        predictor, box_ahead(), Goal.from_config(ONE_MOVE, LAYOUT))
    return plan, [tuple(p["actions"]) for p in plan.stats["plans"]]


def undone(plan) -> bool:
    """A step starts by undoing the last atomic turn of the step before it."""
    return any((a.split("+")[-1], b.split("+")[0]) in CANCEL for a, b in zip(plan, plan[1:]))


def test_turning_back_is_not_a_way_past_the_box() -> None:
    """Every plan of three steps (bfs, mode all): without skip_reversals "turn, turn back,
    forward" is among them, predicted to pass the box it drives into; with it none of the
    plans holds a turn undone by the next step, and the detour is still found."""
    plain, every = every_plan(ForgetfulPredictor())
    assert ("turn-left", "turn-right", "move-forward") in every
    skipping, kept = every_plan(ForgetfulPredictor(), skip_reversals=True)
    assert kept and not any(undone(p) for p in kept)
    assert set(kept) == {p for p in every if not undone(p)}
    assert skipping.actions == plain.actions == ["turn-left", "move-forward", "turn-right"]
    best = registry.build("planner", {"name": "best_first", "skip_reversals": True}).plan(
        ForgetfulPredictor(), box_ahead(), Goal.from_config(ONE_MOVE, LAYOUT))
    assert best.actions == ["turn-left", "move-forward", "turn-right"]
    # the pairs come from what the model says the actions usually do
    assert reversals(ForgetfulPredictor(), LAYOUT, 0.02) == {("turn-left", "turn-right"), ("turn-right", "turn-left")}
    assert reversals(MovesPredictor(), LAYOUT, 0.02) == frozenset()        # no mean_effect: nothing skipped


class ForgetfulTurnsPredictor(ForgetfulPredictor):
    """ForgetfulPredictor with the two 90-degree turns learned as sequences: their effect is
    their two turns', one after the other."""

    actions = ForgetfulPredictor.actions + ("turn-left+turn-left", "turn-right+turn-right")

    def predict_action(self, action, entities):
        e = np.atleast_2d(entities).astype(np.float64)
        total = np.zeros(e.shape)
        for part in action.split("+"):
            _, effect = super().predict_action(part, e)
            e, total = e + effect, total + effect
        return np.zeros(len(e), dtype=np.int64), total


def test_a_sequence_that_ends_in_a_turn_is_not_undone_by_the_next_step() -> None:
    """"turn-left+turn-left turn-right" is "turn-left" predicted through a view that lost the
    box: skipped like "turn-left turn-right", by the sequence's last atomic action."""
    # merge_states off: a pair that turns back reaches the start's state, which would be
    # merged away and not listed
    _, every = every_plan(ForgetfulTurnsPredictor(), merge_states=False)
    _, kept = every_plan(ForgetfulTurnsPredictor(), merge_states=False, skip_reversals=True)
    assert ("turn-left+turn-left", "turn-right+turn-right", "move-forward") in every
    assert ("turn-right+turn-right", "turn-left+turn-left", "move-forward") in every
    assert kept and not any(undone(p) for p in kept)
    assert set(kept) == {p for p in every if not undone(p)}
    assert ("turn-left", "move-forward", "turn-right") in kept
