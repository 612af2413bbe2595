"""Compact states, no-op pruning, state merging and the search budget (issue 13).

The pruned searches must return exactly the plans of Algorithm 1 as written on models
whose best plan is known; the budget must stop a search at the same node every time, with
its own one-line message; compact predictions must equal full ones.
"""

from __future__ import annotations

import dataclasses

import math
import re

import numpy as np
import pytest

from affexp.errors import ConfigError
from affexp.execution.report import format_results_table, summary_metrics
from affexp.features.layout import Block, FeatureLayout
from affexp.learning.fit import fit_affordance_model
from affexp.planning import EffectId, Goal, Term
from affexp.planning.best_first import BestFirstSearch
from affexp.planning.bfs import BreadthFirstSearch
from affexp.sequences.macros import Macro, MacroPredictor
from affexp.stages.plan import plan as plan_stage
from affexp.stages.plan import plan_to_dict
from affexp.testing.learning import synthetic_relations, thesis_layout
from affexp.testing.planning import BUDGET_MESSAGE, RandomPredictor, ToyPredictor, goal_reaching_sequences, toy_entity

F, TL, TR, LIFT, DROP = "move-forward", "turn-left", "turn-right", "lift", "drop"
ALGORITHM_1 = {"compact": False, "prune_noops": False, "merge_states": False}
STRATEGIES = [BreadthFirstSearch, BestFirstSearch]


def best_plan(model, entity, goal, max_depth):
    """Brute force: every action sequence, shallowest, then smallest error, then lexicographic."""
    if goal.satisfied(entity[None, :], np.zeros((1, entity.size)))[0]:
        return [], []
    for depth in range(1, max_depth + 1):
        found = list(goal_reaching_sequences(model, entity, goal, depth, min_depth=depth))
        if found:
            _, _, seq, ids = min(found)
            return [model.actions[a] for a in seq], ids
    return [], []


def same(a, b):
    return (a.found, a.actions, a.effect_ids, round(a.goal_distance, 9) if a.found else None) == \
        (b.found, b.actions, b.effect_ids, round(b.goal_distance, 9) if b.found else None)


TOY_CASES = [
    ("advance, clear", dict(effect=[Term("encoder.translation", target=1.2), Term("encoder.rotation", target=0.0)]),
     toy_entity(8.0), [F, F, F]),
    ("advance, box 0.9 m", dict(effect=[Term("encoder.translation", target=1.2), Term("encoder.rotation", target=0.0)]),
     toy_entity(0.9), [F, LIFT, F, F]),
    ("advance, box under magnet", dict(effect=[Term("encoder.translation", target=1.2),
                                               Term("encoder.rotation", target=0.0)]), toy_entity(0.5), [LIFT, F, F, F]),
    ("lift, box 1.3 m", dict(effect=[Term("crane.tension", min=4.0)]), toy_entity(1.3), [F, F, LIFT]),
    ("lift id, box 1.7 m", dict(effect_id=EffectId("lift", 1)), toy_entity(1.7), [F, F, F, LIFT]),
    ("drop, then advance", dict(effect=[Term("crane.tension", max=-4.0), Term("encoder.translation", target=0.8)]),
     toy_entity(8.0, tension=9.8), [F, F, DROP]),
    # turning left and right reach the same state in either order: the queue-order one wins
    ("look away twice, heading kept", dict(effect=[Term("encoder.rotation", target=0.0)],
                                          entity=[Term("scan.mean[0,0]", min=4.5)]), toy_entity(0.5), [TL, TR]),
]


@pytest.mark.parametrize("cls", STRATEGIES, ids=["bfs", "best_first"])
@pytest.mark.parametrize("label, terms, start, expected", TOY_CASES, ids=[c[0] for c in TOY_CASES])
def test_pruned_searches_return_the_best_plan_of_algorithm_1(cls, label, terms, start, expected):
    toy = ToyPredictor()
    goal = Goal(toy.layout, **terms)
    assert best_plan(toy, start, goal, len(expected))[0] == expected
    written = cls(**ALGORITHM_1).plan(toy, start, goal)
    assert written.actions == expected
    for switches in ({}, {"merge_states": False}, {"prune_noops": False}, {"compact": False},
                     {"noop_tolerance": 0.0, "merge_tolerance": 0.0}):
        pruned = cls(**switches).plan(toy, start, goal)
        assert same(pruned, written), (label, switches)
        assert pruned.nodes_expanded <= written.nodes_expanded


def test_the_prunings_do_prune_on_the_toy():
    toy = ToyPredictor()
    never = Goal(toy.layout, entity=[Term("scan.mean[0,1]", target=0.0)])       # nothing reaches it
    written = BreadthFirstSearch(**ALGORITHM_1).plan(toy, toy_entity(8.0), never)
    pruned = BreadthFirstSearch().plan(toy, toy_entity(8.0), never)
    assert written.nodes_expanded == 781 and not written.found
    # lift and drop with nothing to lift or drop change nothing; TL TR = TR TL
    assert pruned.stats["noops"] > 0 and pruned.stats["merged"] > 0
    assert pruned.nodes_expanded < written.nodes_expanded / 4
    assert pruned.stats["status"] == written.stats["status"] == "no_plan"
    # ahead and tension (what the actions read) and the goal's scan.mean[0,1]; not the encoders
    assert pruned.stats["state_features"] == 3 and written.stats["state_features"] == 5
    assert pruned.stats["compact"] and not written.stats["compact"]


class Nudged(ToyPredictor):
    """The toy with "nothing happens" effects of lift and drop replaced by a small tension change."""

    def __init__(self, nudge: float):
        super().__init__()
        for a in (LIFT, DROP):
            self.prototypes[a] = self.prototypes[a].copy()
            self.prototypes[a][0, 4] = nudge


@pytest.mark.parametrize("fraction, pruned", [(0.01, True), (0.03, False)])
def test_noops_are_judged_on_the_effect_vector_within_the_tolerance(fraction, pruned):
    model = Nudged(fraction * 20.0)           # tension's max_change is 20 N; the tolerance is 2 % of it
    goal = Goal(model.layout, effect=[Term("encoder.translation", target=1.2), Term("encoder.rotation", target=0.0)])
    plan = BreadthFirstSearch().plan(model, toy_entity(8.0), goal)   # nothing in the way: only lift/drop can be no-ops
    assert plan.actions == [F, F, F] == BreadthFirstSearch(**ALGORITHM_1).plan(model, toy_entity(8.0), goal).actions
    assert (plan.stats["noops"] > 0) == pruned
    # a blocked move-forward (2 cm of 1.6 m, 1.25 %) is a no-op too
    assert BreadthFirstSearch().plan(model, toy_entity(0.5), goal).stats["noops"] > 0


def random_case(seed):
    layout = FeatureLayout([Block("scan.mean", "scanner", (3, 3), 8.0),
                            Block("encoder.translation", "encoders", (), 1.6),
                            Block("encoder.rotation", "encoders", (), math.pi / 4),
                            Block("crane.tension", "crane", (), 20.0)])
    rng = np.random.default_rng(seed)
    model = RandomPredictor(layout, n_classes=3, seed=seed)
    start = rng.uniform(-1, 1, layout.n_features) * layout.max_change * 0.3
    e, total = start.copy(), np.zeros_like(start)
    for _ in range(int(rng.integers(1, 6))):
        _, eff = model.predict_action(model.actions[int(rng.integers(5))], e[None, :])
        e, total = e + eff[0], total + eff[0]
    picks = rng.choice(layout.n_features, size=int(rng.integers(1, 4)), replace=False)
    return model, start, Goal(layout, effect=[Term(layout.name(int(i)), target=float(total[i])) for i in picks])


def test_merging_never_removes_the_best_plan_on_many_random_goals():
    merged = 0
    for seed in range(40):
        model, start, goal = random_case(seed)
        for cls in STRATEGIES:
            written, pruned = cls(**ALGORITHM_1).plan(model, start, goal), cls().plan(model, start, goal)
            assert same(pruned, written), (seed, cls.name)
            merged += pruned.stats.get("merged", 0)
        if seed < 6:
            assert best_plan(model, start, goal, 4)[0] == (written.actions if len(written.actions) <= 4 else [])
            assert written.found or not best_plan(model, start, goal, 4)[0]
    assert merged > 100                       # the random models' thresholded effects commute often


class Line:
    """Four actions on one feature: down -1, stay 0, and two identical ups +1."""

    actions = ("down", "stay", "up-a", "up-b")
    layout = FeatureLayout([Block("encoder.translation", "encoders", (), 1.6)])
    step = {"down": -1.0, "stay": 0.0, "up-a": 1.0, "up-b": 1.0}

    def predict_action(self, action, entities):
        return np.zeros(len(entities), dtype=np.int64), np.full((len(entities), 1), self.step[action])


@pytest.mark.parametrize("cls", STRATEGIES, ids=["bfs", "best_first"])
def test_plans_deeper_than_the_tree_codes_keep_queue_order(cls):
    # 4 actions: codes fit 31 levels; 40 ups need the action-sequence order beyond that.
    model, goal = Line(), Goal(Line.layout, effect=[Term("encoder.translation", target=40.0, tolerance=0.5)])
    plan = cls(max_depth=60).plan(model, np.zeros(1), goal)
    assert plan.actions == ["up-a"] * 40 and plan.stats["status"] == "found"
    assert plan.nodes_expanded < 200           # 81 distinct states, not 4**40 nodes


@pytest.mark.parametrize("cls", STRATEGIES, ids=["bfs", "best_first"])
@pytest.mark.parametrize("max_nodes", [1, 7, 50])
def test_the_budget_stops_a_search_deterministically(cls, max_nodes):
    toy = ToyPredictor()
    never = Goal(toy.layout, effect_id=EffectId("lift", 7))
    runs = [cls(max_depth=100, max_nodes=max_nodes).plan(toy, toy_entity(8.0), never) for _ in range(2)]
    for p in runs:
        assert not p.found and p.nodes_expanded == max_nodes and p.stats["status"] == "budget_exhausted"
        m = BUDGET_MESSAGE.fullmatch(p.stats["message"])
        assert m and int(m.group(1)) == max_nodes and m.group(3) == f" (planner.max_nodes={max_nodes})"
        assert int(m.group(2)) == len(p.stats["expanded_per_depth"]) - 1
    assert runs[0].stats == runs[1].stats


def test_bfs_spends_its_budget_in_algorithm_1_queue_order():
    toy = ToyPredictor()
    goal = Goal(toy.layout, effect=[Term("encoder.translation", target=1.2), Term("encoder.rotation", target=0.0)])
    start = toy_entity(0.9)                # best plan F LIFT F F: its depth-3 node is 16th in the queue
    full = BreadthFirstSearch(max_depth=5, max_nodes=781, **ALGORITHM_1).plan(toy, start, goal)
    assert full.stats["status"] == "found" and not full.stats["truncated"]
    short = BreadthFirstSearch(max_nodes=31 + 15, **ALGORITHM_1).plan(toy, start, goal)
    assert not short.found and short.stats["expanded_per_depth"] == [1, 5, 25, 15]
    assert short.stats["message"] == "budget exhausted after 46 nodes at depth 3 (planner.max_nodes=46)"
    enough = BreadthFirstSearch(max_nodes=31 + 16, **ALGORITHM_1).plan(toy, start, goal)
    assert enough.actions == [F, LIFT, F, F] and enough.stats["truncated"] and enough.stats["status"] == "found"
    assert enough.stats["message"].endswith("budget exhausted after 47 nodes at depth 3 (planner.max_nodes=47), "
                                            "so it is the best plan found so far")
    never = Goal(toy.layout, entity=[Term("scan.mean[0,1]", target=0.0)])
    assert BreadthFirstSearch(max_nodes=781, **ALGORITHM_1).plan(toy, start, never).stats["status"] == "no_plan"
    assert BreadthFirstSearch(max_nodes=780, **ALGORITHM_1).plan(toy, start, never).stats["message"] == \
        "budget exhausted after 780 nodes at depth 4 (planner.max_nodes=780)"


@pytest.mark.parametrize("cls", STRATEGIES, ids=["bfs", "best_first"])
def test_no_max_depth_exhausts_memory(cls):
    layout = FeatureLayout([Block("scan.mean", "scanner", (30, 30), 8.0), Block("crane.tension", "crane", (), 20.0)])
    model = RandomPredictor(layout, n_classes=3, seed=2)
    never = Goal(layout, effect_id=EffectId("lift", 99))
    plan = cls(max_depth=10 ** 9, max_nodes=10 ** 9, max_memory_mb=8).plan(model, np.full(901, 2.0), never)
    assert plan.stats["status"] == "budget_exhausted" and plan.stats["memory_estimate_mb"] <= 8
    assert re.fullmatch(r"budget exhausted after \d+ nodes at depth \d+ \(planner\.max_memory_mb=8 holds "
                        r"(\d+) nodes of 901 features\)", plan.stats["message"])
    assert plan.nodes_expanded == plan.stats["node_budget"] < 2000
    with pytest.raises(ConfigError, match="max_memory_mb=0.001 cannot hold one search node"):
        cls(max_memory_mb=0.001).plan(model, np.full(901, 2.0), never)


@pytest.mark.parametrize("key, value, message", [
    ("max_memory_mb", 0, "max_memory_mb must be a number > 0"),
    ("noop_tolerance", -0.1, "noop_tolerance must be a number >= 0"),
    ("merge_tolerance", 1e-15, r"merge_tolerance must be a number >= 0 \(0, or at least 1e-12\)"),
    ("compact", "yes", "compact must be true or false"),
    ("merge_states", 1, "merge_states must be true or false"),
])
@pytest.mark.parametrize("cls", STRATEGIES, ids=["bfs", "best_first"])
def test_bad_pruning_and_budget_params_are_config_errors(cls, key, value, message):
    with pytest.raises(ConfigError, match=message):
        cls(**{key: value})


# --------------------------------------------------------------- a learned model
@pytest.fixture(scope="module")
def learned():
    layout = thesis_layout(grid=8, bins=3)
    d = synthetic_relations(layout, 30, seed=4)
    model = fit_affordance_model(d["entities"], d["effects"], d["actions"], layout,
                                 clusterer={"name": "kmeans", "n_clusters": 5}, classifier={"name": "svm"},
                                 settings={"relieff": {"n_features": 40, "samples_per_class": 10}}, seed=0)
    return model, np.asarray(d["entities"], dtype=np.float64)


def test_compact_predictions_equal_full_ones(learned):
    model, entities = learned
    index = np.unique(np.concatenate([model.reads(a) for a in model.actions] + [np.array([5, 77])]))
    compact = model.compact(index)
    rng = np.random.default_rng(0)
    batch = entities[:40] + rng.normal(0, 0.05, (40, entities.shape[1]))
    for a in model.actions:
        ids, eff = model.predict_action(a, batch)
        c_ids, c_eff = compact.predict_action(a, batch[:, index])
        np.testing.assert_array_equal(c_ids, ids)
        np.testing.assert_array_equal(c_eff, eff[:, index])
        assert set(model.writes(a)) >= set(np.flatnonzero(np.any(eff != 0, axis=0)))
    with pytest.raises(ConfigError, match="lacks 1 feature\\(s\\) that action 'move-forward' reads"):
        model.compact(np.setdiff1d(index, model.reads("move-forward")[:1]))
    macro = Macro.from_model(dataclasses.replace(model["move-forward"], action="move-forward+move-forward"))
    both = MacroPredictor(model, [macro])
    index = np.unique(np.concatenate([both.reads(a) for a in both.actions]))
    for a in both.actions:
        ids, eff = both.predict_action(a, batch)
        c_ids, c_eff = both.compact(index).predict_action(a, batch[:, index])
        np.testing.assert_array_equal(c_ids, ids)
        np.testing.assert_array_equal(c_eff, eff[:, index])


GOALS = {
    "advance": {"effect": [{"feature": "encoder.translation", "target": 0.8}, {"feature": "encoder.rotation",
                                                                              "target": 0.0}]},
    "lift": {"effect": [{"feature": "crane.tension", "min": 4.0}]},
    "approach": {"entity": [{"feature": "scan.mean[5:7,3:5]", "reduce": "mean", "max": 0.5}]},
    "stack": {"effect": [{"feature": "scan.mean[4:6,3:5]", "reduce": "mean", "max": -0.25},
                         {"feature": "crane.tension", "max": -4.0}]},
}


@pytest.mark.parametrize("name", sorted(GOALS))
def test_a_learned_model_plans_the_same_with_and_without_the_prunings(learned, name):
    model, entities = learned
    for row in range(0, 150, 15):
        e = entities[row]
        written = plan_stage(model, e, GOALS[name], {"name": "bfs", "max_depth": 3, **ALGORITHM_1})
        for cfg in ({"name": "bfs", "max_depth": 3}, {"name": "best_first", "max_depth": 3}):
            pruned = plan_stage(model, e, GOALS[name], cfg)
            assert same(pruned, written), (name, row, cfg["name"])
            assert pruned.stats["compact"] and pruned.stats["state_features"] < model.layout.n_features / 4
            if pruned.found:
                np.testing.assert_array_equal(pruned.total_effect, written.total_effect)


def test_status_and_message_reach_the_plan_summary_and_the_results_table():
    toy = ToyPredictor()
    goal = {"effect_id": {"action": "lift", "id": 7}}
    plan = plan_stage(toy, toy_entity(8.0), goal, {"name": "bfs", "max_depth": 100, "max_nodes": 20})
    summary = plan_to_dict(plan, toy.layout)
    assert summary["status"] == "budget_exhausted" and summary["truncated"]
    assert summary["message"].startswith("budget exhausted after 20 nodes at depth ")
    line = {"goal": "lift", "name": "deep", "plan_found": False, "plan": [], "executed": False, "replans": 0,
            "expect_plan": None, "success": None, "detections": [], "plan_status": summary["status"],
            "plan_message": summary["message"]}
    assert summary["message"] in format_results_table([line])
    assert summary_metrics([line])["all/plan_budget_exhausted"] == 1.0
    done = plan_to_dict(plan_stage(toy, toy_entity(8.0), {"effect_id": {"action": "lift", "id": 1}}, {"name": "bfs"}),
                        toy.layout)
    assert done["status"] == "no_plan" and re.fullmatch(r"no plan within depth 5 \(\d+ nodes expanded\)", done["message"])
