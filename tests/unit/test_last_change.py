"""``planner.min_last_change``: a plan's last step must change what the goal measures.

In the toy world (affexp/testing/planning.py) a move into a box 0.5 m ahead is blocked and
still creeps 2 cm forward. A goal of 41 cm driven is then "reached" by driving 40 cm up to
the box and creeping - a last step of 0.25 of the goal's scale (5 % of the translation's
1.6 m maximum change: 8 cm). The stack scenes' false plans were of this kind: a drop after
a drop, predicted from a view where the crane had already let go, tipping the predicted
view under the 0.25 m bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from affexp.errors import ConfigError
from affexp.planning import Goal, Term
from affexp.planning.best_first import BestFirstSearch
from affexp.planning.bfs import BreadthFirstSearch
from affexp.testing.planning import ToyPredictor, toy_entity

DRIVEN = Goal(ToyPredictor().layout, entity=[Term("encoder.translation", min=0.41)], name="driven")


@pytest.mark.parametrize("strategy", [BreadthFirstSearch, BestFirstSearch])
def test_a_plan_whose_last_step_only_creeps_over_the_bound_is_not_taken(strategy: type) -> None:
    model, start = ToyPredictor(), toy_entity(ahead=0.9)
    creep = strategy().plan(model, start, DRIVEN)
    assert creep.actions == ["move-forward", "move-forward"] and creep.effect_ids == [0, 1]   # 1: blocked
    for rule in (1.0, {"driven": 1.0}):
        plan = strategy(min_last_change=rule).plan(model, start, DRIVEN)
        # turn away from the box first: the last move then drives its full 40 cm
        assert len(plan.actions) == 3 and plan.actions[-1] == "move-forward" and plan.effect_ids[-1] == 0
        assert plan.steps[-1].predicted_entity[2] == pytest.approx(0.8)
    # a rule for other goals leaves this one alone
    assert strategy(min_last_change={"stack": 1.0}).plan(model, start, DRIVEN).actions == creep.actions
    # 0.25 scales is enough at a threshold of 0.2
    assert strategy(min_last_change=0.2).plan(model, start, DRIVEN).actions == creep.actions


def test_a_turned_down_plan_counts_against_the_plan_checks_budget() -> None:
    from test_plan_check import CLOSER, EMPTY, world

    # moves of 0.3 m: "0.5 m closer" is reached by the second move, 0.75 of the goal's scale
    model = world(move_by=0.3)
    assert BreadthFirstSearch(min_agreement=0.6).plan(model, EMPTY, CLOSER).actions == ["move-forward"] * 2
    plain = BreadthFirstSearch(min_agreement=0.6, max_depth=2).plan(model, EMPTY, CLOSER).stats["plan_check"]
    plan = BreadthFirstSearch(min_agreement=0.6, max_depth=2, min_last_change=1.0).plan(model, EMPTY, CLOSER)
    check = plan.stats["plan_check"]
    # the same plans are checked; the one the replays agreed with is turned down too
    assert not plan.found and check["plans_checked"] == plain["plans_checked"] == check["plans_rejected"]
    assert plain["plans_rejected"] == plain["plans_checked"] - 1
    # with a budget of one check, the turn it turns down first ends the search at once
    spent = BreadthFirstSearch(min_agreement=0.6, max_plans_checked=1, min_last_change=1.0).plan(model, EMPTY, CLOSER)
    assert not spent.found and spent.stats["plan_check"]["spent"]


@pytest.mark.parametrize("bad", [-1.0, "stack", {"stack": -2}, {1: 1.0}, True, float("nan")])
def test_a_bad_min_last_change_is_a_one_line_error(bad) -> None:
    with pytest.raises(ConfigError, match="min_last_change") as err:
        BreadthFirstSearch(min_last_change=bad)
    assert "\n" not in str(err.value)


def test_min_last_change_is_a_parameter_of_both_planners() -> None:
    for strategy in (BreadthFirstSearch, BestFirstSearch):
        assert strategy(min_last_change={"stack": 1.0}).get_params()["min_last_change"] == {"stack": 1.0}
        assert np.isclose(strategy(min_last_change=0.5).get_params()["min_last_change"], 0.5)
