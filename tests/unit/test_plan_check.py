"""The plan check: a plan counts only if it also works in the most similar situations met.

A hand-built world where the answer is known: in an empty view, turning left once showed an
object close ahead (1 of 5 tries: it stood beside the robot, out of sight), and a classifier
that always says "it appears" makes "turn-left" a one-step plan for "something comes 0.5 m
closer"; two moves forward always bring the view 0.8 m closer.
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.dummy import DummyClassifier

from affexp.errors import ConfigError
from affexp.learning.effect_predictors import NeighborEffects
from affexp.learning.model import ActionModel, AffordanceModel
from affexp.planning import Goal, Term
from affexp.planning.best_first import BestFirstSearch
from affexp.planning.bfs import BreadthFirstSearch
from affexp.planning.plan_check import NeighborRollouts
from affexp.testing.planning import toy_layout

LAYOUT = toy_layout()          # scan.mean[0,0] ahead, scan.mean[0,1], translation, rotation, tension
EMPTY = np.array([8.0, 8.0, 0.0, 0.0, 0.0])
CLOSER = Goal(LAYOUT, effect=[Term("scan.mean[0,0]", max=-0.5)])


def action_model(action: str, effects: np.ndarray, labels: np.ndarray, predicted: int,
                 predictor: NeighborEffects | None) -> ActionModel:
    """Five tries from (nearly) the empty view; the classifier always names class ``predicted``."""
    entities = np.repeat(EMPTY[None, :], len(labels), axis=0)
    entities[:, 1] += np.arange(len(labels)) * 0.01          # distinct, ranked by this feature
    rel_entity = np.arange(LAYOUT.n_features)
    rel_effect = np.flatnonzero(np.abs(effects).sum(axis=0) > 0)
    k = int(labels.max()) + 1
    means = np.stack([effects[labels == c][:, rel_effect].mean(axis=0) for c in range(k)])
    clf = DummyClassifier(strategy="constant", constant=predicted).fit(entities, labels)
    inputs = rel_entity
    if predictor is not None:
        predictor.fit(entities, effects[:, rel_effect], labels, means, relevant_entity=rel_entity,
                      relevant_effect=rel_effect, layout=LAYOUT)
        inputs = predictor.inputs_
    return ActionModel(action=action, relevant_effect=rel_effect, relevant_entity=rel_entity,
                       rows=np.arange(len(labels)), labels=labels, prototypes_mean=means, prototypes_medoid=means,
                       medoid_rows=np.zeros(k, dtype=np.int64), prototype_kind="mean", classifier=clf,
                       entity_weights=np.ones(LAYOUT.n_features, dtype=np.float32), effect_predictor=predictor,
                       effect_inputs=inputs)


def world(predictor: type | None = NeighborEffects, move_by: float = 0.4, lift: bool = False) -> AffordanceModel:
    turn = np.zeros((5, 5))
    turn[:, 3] = np.pi / 4
    turn[2, 0] = -6.5                        # the third most similar try showed an object 1.5 m ahead
    turn_labels = np.array([0, 0, 1, 0, 0])
    move = np.zeros((5, 5))
    move[:, 0], move[:, 2] = -move_by, move_by
    make = (lambda: predictor()) if predictor else (lambda: None)
    models = {
        "move-forward": action_model("move-forward", move, np.zeros(5, dtype=np.int64), 0, make()),
        "turn-left": action_model("turn-left", turn, turn_labels, 1, make()),
    }
    if lift:   # predicted to do nothing (class 0 is empty), though every try moved the view
        lifted = np.zeros((5, 5))
        lifted[:, 0] = -6.5
        lifted[0, 0] = 0.0
        models["lift"] = action_model("lift", lifted, np.array([0, 1, 1, 1, 1]), 0, make())
    return AffordanceModel(LAYOUT, models, report={})


@pytest.mark.parametrize("strategy", [BreadthFirstSearch, BestFirstSearch])
def test_a_plan_that_worked_once_in_five_similar_tries_is_not_taken(strategy: type) -> None:
    model = world()
    assert strategy().plan(model, EMPTY, CLOSER).actions == ["turn-left"]
    checked = strategy(min_agreement=0.6).plan(model, EMPTY, CLOSER)
    assert checked.actions == ["move-forward", "move-forward"]
    assert checked.stats["plan_check"]["plans_rejected"] >= 1
    # one in five is enough at a threshold of 0.2
    assert strategy(min_agreement=0.2).plan(model, EMPTY, CLOSER).actions == ["turn-left"]


def test_agreement_is_the_share_of_rollouts_that_reach_the_goal() -> None:
    model = world()
    check = NeighborRollouts(model, EMPTY, CLOSER, rollouts=5, min_agreement=0.6)
    np.testing.assert_allclose(check.agreement([["turn-left"], ["move-forward", "move-forward"], ["move-forward"]]),
                               [0.2, 1.0, 0.0])
    # with only the two most similar tries, the turn never showed anything
    assert NeighborRollouts(model, EMPTY, CLOSER, rollouts=2, min_agreement=0.5).agreement([["turn-left"]])[0] == 0.0


def test_ranked_predictions_are_the_real_effects_of_the_nearest_tries_whatever_their_class() -> None:
    model = world()
    starts = np.repeat(EMPTY[None, :], 5, axis=0)
    ids, effects = model.predict_action_ranked("turn-left", starts, np.arange(5))
    assert ids.tolist() == [0, 0, 1, 0, 0]
    np.testing.assert_allclose(effects[:, 0], [0, 0, -6.5, 0, 0])
    np.testing.assert_allclose(effects[:, 3], np.pi / 4)


def test_a_model_without_instances_or_a_bad_value_fails_in_one_line() -> None:
    with pytest.raises(ConfigError, match="effect_predictor=neighbors or set planner.min_agreement=null"):
        BreadthFirstSearch(min_agreement=0.6).plan(world(predictor=None), EMPTY, CLOSER)
    for bad in ({"min_agreement": 1.5}, {"min_agreement": True}, {"rollouts": 0}):
        with pytest.raises(ConfigError, match="min_agreement|rollouts"):
            BreadthFirstSearch(**bad)


def test_a_step_predicted_to_change_nothing_does_not_complete_a_checked_plan() -> None:
    """``turn-left lift``: the turn's predicted effect already satisfies the goal and the lift
    is predicted to change nothing, yet its replays (whose lifts moved the view) agree; the
    plan without the lift was turned down, so the plan with it is no plan either."""
    model = world(move_by=0.2, lift=True)
    assert BreadthFirstSearch(prune_noops=False).plan(model, EMPTY, CLOSER).actions == ["turn-left"]
    plan = BreadthFirstSearch(min_agreement=0.6).plan(model, EMPTY, CLOSER)
    assert plan.actions == ["move-forward"] * 3
    assert NeighborRollouts(model, EMPTY, CLOSER, 5, 0.6).agreement([["turn-left", "lift"]])[0] >= 0.6


@pytest.mark.parametrize("strategy", [BreadthFirstSearch, BestFirstSearch])
def test_the_budget_of_checks_ends_the_search_with_no_plan(strategy: type) -> None:
    """``max_plans_checked``: "turn-left" is the first plan checked and turned down (one in
    five), so with one check allowed there is no plan, said why in one line; with room for
    more checks the plan is the unbounded search's."""
    model = world()
    plan = strategy(min_agreement=0.6, max_plans_checked=1).plan(model, EMPTY, CLOSER)
    assert not plan.found
    assert plan.stats["status"] == "no_plan"
    assert "max_plans_checked=1" in plan.stats["message"] and "\n" not in plan.stats["message"]
    check = plan.stats["plan_check"]
    assert (check["plans_checked"], check["plans_rejected"], check["spent"]) == (1, 1, True)
    unbounded = strategy(min_agreement=0.6).plan(model, EMPTY, CLOSER)
    roomy = strategy(min_agreement=0.6, max_plans_checked=100).plan(model, EMPTY, CLOSER)
    assert roomy.actions == unbounded.actions == ["move-forward", "move-forward"]
    assert roomy.stats["plan_check"]["plans_checked"] == unbounded.stats["plan_check"]["plans_checked"]
    assert not roomy.stats["plan_check"]["spent"]


def test_checks_past_the_budget_are_turned_down_unchecked() -> None:
    check = NeighborRollouts(world(), EMPTY, CLOSER, rollouts=5, min_agreement=0.6, max_plans_checked=2)
    plans = [["turn-left"], ["move-forward", "move-forward"], ["move-forward", "move-forward"]]
    assert check.accept(plans).tolist() == [False, True, False]
    assert (check.checked, check.rejected, check.unchecked, check.spent) == (2, 1, 1, True)
    assert check.accept([["move-forward", "move-forward"]]).tolist() == [False]


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "64"])
def test_a_bad_budget_of_checks_fails_in_one_line(bad: object) -> None:
    with pytest.raises(ConfigError, match="max_plans_checked must be null or an integer >= 1"):
        BreadthFirstSearch(min_agreement=0.6, max_plans_checked=bad)
