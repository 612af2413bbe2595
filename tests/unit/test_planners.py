"""Search strategies: provably best plans on hand-built models, bfs vs best-first, stage, configs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from affexp import registry
from affexp.errors import ConfigError, DataError
from affexp.features.layout import Block, FeatureLayout
from affexp.planning import EffectId, Goal, Term
from affexp.planning.best_first import BestFirstSearch
from affexp.planning.bfs import BreadthFirstSearch
from affexp.recording import Recorder
from affexp.stages.plan import plan as plan_stage
from affexp.stages.plan import plan_to_dict
from affexp.testing import check_search_strategy
from affexp.testing.planning import RandomPredictor, ToyPredictor, goal_reaching_sequences, toy_entity

CONF = Path(__file__).resolve().parents[2] / "conf" / "planner"
F, TL, TR, LIFT, DROP = "move-forward", "turn-left", "turn-right", "lift", "drop"
#: The switches that turn the default search into Algorithm 1 as written.
ALGORITHM_1 = {"compact": False, "prune_noops": False, "merge_states": False}


def brute_force(model, entity, goal, max_depth):
    """Every action sequence up to ``max_depth``, one entity at a time: (best, all plans)."""
    zero = np.zeros((1, entity.size))
    if goal.satisfied(entity[None, :], zero)[0]:
        return [], [(0, round(float(goal.error(entity[None, :], zero)[0]), 9), ())]
    found = sorted((depth, error, seq) for depth, error, seq, _ in goal_reaching_sequences(model, entity, goal, max_depth))
    best = [model.actions[a] for a in found[0][2]] if found else None
    return best, found


class NoBounds:
    """A predictor that does not offer effect_bounds()."""

    def __init__(self, model):
        self.actions = model.actions
        self._model = model

    def predict_action(self, action, entities):
        return self._model.predict_action(action, entities)


@pytest.fixture()
def toy():
    return ToyPredictor()


def advance(layout):
    return Goal(layout, name="advance", effect=[Term("encoder.translation", target=1.2),
                                               Term("encoder.rotation", target=0.0)])


STRATEGIES = [BreadthFirstSearch(), BreadthFirstSearch(mode="all"), BreadthFirstSearch(max_depth=3, batch_size=2),
              BestFirstSearch(), BestFirstSearch(weight=0.0), BestFirstSearch(weight=4.0, max_depth=2)]


@pytest.mark.parametrize("strategy", STRATEGIES, ids=lambda s: f"{type(s).__name__}{s.get_params()}")
def test_conformance(strategy):
    check_search_strategy(strategy)


@pytest.mark.parametrize("strategy", [BreadthFirstSearch(), BreadthFirstSearch(mode="all"), BestFirstSearch(),
                                      BestFirstSearch(weight=3.0)], ids=lambda s: str(s.get_params()))
@pytest.mark.parametrize("ahead, expected", [
    (8.0, [F, F, F]),                 # clear way: three forward moves
    (0.9, [F, LIFT, F, F]),           # a box 0.9 m ahead: drive up, lift it, drive on
    (0.5, [LIFT, F, F, F]),           # the box under the magnet: lift first
])
def test_advance_gives_the_provably_best_plan(toy, strategy, ahead, expected):
    start = toy_entity(ahead)
    plan = strategy.plan(toy, start, advance(toy.layout))
    assert plan.found and plan.actions == expected
    assert plan.actions == brute_force(toy, start, advance(toy.layout), 4)[0]
    assert plan.total_effect[2] == pytest.approx(1.2)
    assert plan.goal_distance == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(plan.steps[-1].predicted_entity, start + plan.total_effect)


@pytest.mark.parametrize("strategy", [BreadthFirstSearch(), BestFirstSearch()], ids=["bfs", "best_first"])
def test_equal_depth_plans_are_ranked_by_goal_distance_then_queue_order(toy, strategy):
    # From under the box, 0.03..0.81 m of travel: [F, F] (0.04 m) comes first in the queue,
    # but [turn-left, F] and [turn-right, F] and [lift, F] travel 0.4 m, nearer the 0.42 target;
    # of those, turn-left comes first in the action order.
    goal = Goal(toy.layout, effect=[Term("encoder.translation", target=0.42, tolerance=0.39)])
    plan = strategy.plan(toy, toy_entity(0.5), goal)
    assert plan.actions == [TL, F]
    assert plan.goal_distance == pytest.approx(0.02 / 0.39)


def test_mode_all_lists_every_plan_best_first(toy):
    start, goal = toy_entity(0.9), advance(toy.layout)
    plan = BreadthFirstSearch(mode="all", max_depth=4, **ALGORITHM_1).plan(toy, start, goal)
    _, every = brute_force(toy, start, goal, 4)
    listed = plan.stats["plans"]
    assert plan.stats["plans_found"] == len(every) == len(listed)
    assert [p["actions"] for p in listed] == [[toy.actions[a] for a in seq] for _, _, seq in every]
    assert plan.actions == listed[0]["actions"]
    assert plan.nodes_expanded == 1 + 5 + 25 + 125          # every node above the last level


def test_goal_forms_entity_and_effect_id(toy):
    lift_entity = Goal(toy.layout, entity=[Term("crane.tension", min=5.0)])
    lift_id = Goal(toy.layout, effect_id=EffectId("lift", 1))
    stack = Goal(toy.layout, effect=[Term("crane.tension", max=-4.0)])
    for strategy in (BreadthFirstSearch(), BestFirstSearch()):
        assert strategy.plan(toy, toy_entity(1.3), lift_entity).actions == [F, F, LIFT]
        assert strategy.plan(toy, toy_entity(1.3), lift_id).actions == [F, F, LIFT]
        assert strategy.plan(toy, toy_entity(8.0, tension=9.8), stack).actions == [DROP]
        assert not strategy.plan(toy, toy_entity(8.0), lift_id).found    # nothing within 5 moves to lift


def test_depth_zero_and_unreachable(toy):
    held = Goal(toy.layout, entity=[Term("crane.tension", min=5.0)])
    for strategy in (BreadthFirstSearch(), BestFirstSearch()):
        plan = strategy.plan(toy, toy_entity(8.0, tension=9.8), held)
        assert plan.found and plan.steps == () and plan.nodes_expanded == 0
        assert np.all(plan.total_effect == 0)
    never = Goal(toy.layout, entity=[Term("scan.mean[0,1]", target=0.0)])
    plan = BreadthFirstSearch(**ALGORITHM_1).plan(toy, toy_entity(0.9), never)
    assert not plan.found and plan.nodes_expanded == (5 ** 5 - 1) // 4 and math.isinf(plan.goal_distance)
    assert plan.stats["closest"]["distance"] > 0
    assert plan.stats["status"] == "no_plan" and plan.stats["message"] == "no plan within depth 5 (781 nodes expanded)"
    # best-first proves it from the start node: no action changes that feature
    plan = BestFirstSearch().plan(toy, toy_entity(0.9), never)
    assert not plan.found and plan.nodes_expanded == 0


def random_case(seed):
    layout = FeatureLayout([Block("scan.mean", "scanner", (3, 3), 8.0),
                            Block("encoder.translation", "encoders", (), 1.6),
                            Block("encoder.rotation", "encoders", (), math.pi / 4),
                            Block("crane.tension", "crane", (), 20.0)])
    rng = np.random.default_rng(seed)
    model = RandomPredictor(layout, n_classes=3, seed=seed)
    start = rng.uniform(-1, 1, layout.n_features) * layout.max_change * 0.3
    e, total = start.copy(), np.zeros_like(start)
    for _ in range(int(rng.integers(1, 6))):                   # a reachable total effect
        _, eff = model.predict_action(model.actions[int(rng.integers(5))], e[None, :])
        e, total = e + eff[0], total + eff[0]
    picks = rng.choice(layout.n_features, size=int(rng.integers(1, 4)), replace=False)
    effect_terms = [Term(layout.name(int(i)), target=float(total[i])) for i in picks]
    entity_terms = [Term("scan.mean[0:2,0:3]", reduce="mean", max=float(e[:6].mean()) + 0.2)] if seed % 3 == 0 else []
    return model, start, Goal(layout, effect=effect_terms, entity=entity_terms)


def test_bfs_and_best_first_agree_on_many_random_goals():
    found = 0
    for seed in range(60):
        model, start, goal = random_case(seed)
        a = BreadthFirstSearch().plan(model, start, goal)
        b = BestFirstSearch().plan(model, start, goal)
        assert (a.found, a.actions, a.effect_ids) == (b.found, b.actions, b.effect_ids), seed
        assert a.goal_distance == pytest.approx(b.goal_distance) if a.found else True
        assert b.nodes_expanded <= a.nodes_expanded, seed
        found += a.found
    assert found >= 50                                  # the goals were built to be reachable


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
def test_random_goals_match_exhaustive_search(seed):
    model, start, goal = random_case(seed)
    best, _ = brute_force(model, start, goal, 4)
    for strategy in (BreadthFirstSearch(max_depth=4), BestFirstSearch(max_depth=4, weight=2.0)):
        plan = strategy.plan(model, start, goal)
        assert (plan.actions if plan.found else None) == best


def test_best_first_without_model_bounds_assumes_nothing(toy):
    # h is then 1 for every unsatisfied node: the same plan from the same nodes as bfs
    plan = BestFirstSearch(**ALGORITHM_1).plan(NoBounds(toy), toy_entity(0.9), advance(toy.layout))
    assert plan.actions == [F, LIFT, F, F] and plan.stats["bounds"] == "none"
    bfs = BreadthFirstSearch(**ALGORITHM_1).plan(toy, toy_entity(0.9), advance(toy.layout))
    assert plan.nodes_expanded == bfs.nodes_expanded
    informed = BestFirstSearch(**ALGORITHM_1).plan(toy, toy_entity(0.9), advance(toy.layout))
    assert informed.stats["bounds"] == "model" and informed.nodes_expanded < plan.nodes_expanded / 5


def test_best_first_max_nodes_truncates(toy):
    plan = BestFirstSearch(max_nodes=2).plan(toy, toy_entity(0.9), advance(toy.layout))
    assert plan.stats["truncated"] and plan.nodes_expanded <= 2 and not plan.found
    assert plan.stats["status"] == "budget_exhausted"


def test_batched_frontier_one_call_per_action_per_depth(toy):
    plan = BreadthFirstSearch(**ALGORITHM_1).plan(toy, toy_entity(0.9), advance(toy.layout))
    assert plan.stats["expanded_per_depth"] == [1, 5, 25, 125]
    assert plan.stats["model_calls"] == 4 * 5
    small = BreadthFirstSearch(batch_size=10, **ALGORITHM_1).plan(toy, toy_entity(0.9), advance(toy.layout))
    assert small.actions == plan.actions and small.stats["model_calls"] == 5 * (1 + 1 + 3 + 13)


@pytest.mark.parametrize("make, message", [
    (lambda: BreadthFirstSearch(max_depth=0), "max_depth must be an integer >= 1"),
    (lambda: BestFirstSearch(max_depth=0), "max_depth must be an integer >= 1"),
    (lambda: BreadthFirstSearch(mode="best"), "mode must be one of first, all"),
    (lambda: BestFirstSearch(weight=-1.0), "weight must be a finite number >= 0"),
    (lambda: BestFirstSearch(max_nodes=0), "max_nodes must be an integer >= 1"),
    (lambda: BreadthFirstSearch(batch_size=0), "batch_size must be null or an integer >= 1"),
])
def test_bad_planner_params_are_config_errors(make, message):
    with pytest.raises(ConfigError, match=message):
        make()


def test_bad_inputs(toy):
    goal = advance(toy.layout)
    with pytest.raises(ConfigError, match=r"start entity has shape \(4,\)"):
        BreadthFirstSearch().plan(toy, np.zeros(4), goal)
    with pytest.raises(ConfigError, match="model's actions are"):
        BreadthFirstSearch().plan(toy, toy_entity(), Goal(toy.layout, effect_id=EffectId("jump", 0)))

    class Broken(ToyPredictor):
        def predict_action(self, action, entities):
            ids, eff = super().predict_action(action, entities)
            return ids, eff[:, :3]

    with pytest.raises(DataError, match="returned ids"):
        BestFirstSearch().plan(Broken(), toy_entity(), goal)


@pytest.mark.parametrize("name", ["bfs", "best_first"])
def test_planner_configs_build_through_the_registry(toy, name):
    cfg = yaml.safe_load((CONF / f"{name}.yaml").read_text())
    assert cfg["name"] == name and cfg["max_depth"] == 5
    strategy = registry.build("planner", cfg)
    assert strategy.get_params() == {k: v for k, v in cfg.items() if k != "name"}
    assert strategy.plan(toy, toy_entity(0.9), advance(toy.layout)).actions == [F, LIFT, F, F]
    with pytest.raises(ConfigError, match="has no parameter"):
        registry.build("planner", {**cfg, "depth": 3})


class Metrics:
    def __init__(self):
        self.logged = {}

    def log_metrics(self, metrics, prefix="", step=None):
        self.logged.update({prefix + k: v for k, v in metrics.items()})


def test_plan_stage_and_summary(toy):
    goal_cfg = {"name": "advance", "effect": [{"feature": "encoder.translation", "target": 1.2},
                                              {"feature": "encoder.rotation", "target": 0.0}]}
    tracker = Metrics()
    result = plan_stage(toy, toy_entity(0.9), goal_cfg, {"name": "best_first"}, tracker=tracker)
    assert result.actions == [F, LIFT, F, F]
    assert tracker.logged["plan/found"] == 1.0 and tracker.logged["plan/depth"] == 4.0
    assert tracker.logged["plan/nodes_expanded"] == result.nodes_expanded
    summary = plan_to_dict(result, toy.layout)
    json.dumps(summary, allow_nan=False)
    assert summary["actions"] == [F, LIFT, F, F] and summary["effect_ids"] == [0, 1, 0, 0]
    assert summary["total_effect"]["encoder.translation"] == pytest.approx(1.2)
    assert summary["total_effect"]["crane.tension"] == pytest.approx(9.8)
    assert summary["scan_changed"] == 1
    failed = plan_stage(toy, toy_entity(0.9), {"entity": [{"feature": "scan.mean[0,1]", "target": 0}]}, {"name": "bfs"})
    assert plan_to_dict(failed, toy.layout)["goal_distance"] is None
    with pytest.raises(ConfigError, match="unknown feature"):
        plan_stage(toy, toy_entity(), {"entity": [{"feature": "scan.median", "max": 1}]}, {"name": "bfs"})


def test_search_tree_is_recorded(tmp_path, toy):
    empty = Recorder.to_file(tmp_path / "empty.rrd")
    empty.flush()
    recorder = Recorder.to_file(tmp_path / "plan.rrd")
    plan = BestFirstSearch().plan(toy, toy_entity(0.9), advance(toy.layout), recorder=recorder)
    recorder.flush()
    grown = (tmp_path / "plan.rrd").stat().st_size - (tmp_path / "empty.rrd").stat().st_size
    assert plan.found and grown > 20 * plan.stats["nodes_generated"]      # > 20 bytes per node


class CapturingRecorder:
    """Records what a strategy logs, through the Recorder interface it uses."""

    enabled = True

    def __init__(self):
        self.logged = {}

    def rr(self):
        import rerun

        return rerun

    def log(self, path, archetype, static=False):
        self.logged[path] = archetype


def test_search_tree_paths_and_sizes(toy):
    import rerun as rr

    rec = CapturingRecorder()
    plan = BreadthFirstSearch(**ALGORITHM_1).plan(toy, toy_entity(0.9), advance(toy.layout), recorder=rec)
    assert set(rec.logged) == {"search/tree/nodes", "search/tree/edges", "search/tree/plan"}
    assert isinstance(rec.logged["search/tree/nodes"], rr.Points3D)
    nodes = rec.logged["search/tree/nodes"].positions.as_arrow_array()
    assert len(nodes) == plan.stats["nodes_generated"] == 781
    strips = rec.logged["search/tree/edges"].strips.as_arrow_array()
    assert len(strips) == 780                                   # one edge per non-root node


def test_tree_colours_and_layout(toy):
    from affexp.planning.visual import distance_colors, node_positions

    colors = distance_colors(np.array([0.0, 1.0, 2.0, np.inf]))
    assert colors.tolist() == [[40, 190, 80], [235, 200, 40], [210, 50, 40], [150, 150, 150]]
    from affexp.planning import expansion as ex
    from affexp.planning.states import SearchSpace

    space = SearchSpace.build(toy, advance(toy.layout))
    t, state, eff = ex.start_tree(space, toy_entity())
    kids = ex.expand(space, t, np.array([0]), state, eff)
    pos = node_positions(t)
    assert pos[0].tolist() == [5.0, 0.0, 0.0]
    assert pos[kids.ids, 2].tolist() == [-1.0] * 5
    assert np.all(np.diff(pos[kids.ids, 0]) > 0)               # siblings left to right in action order
