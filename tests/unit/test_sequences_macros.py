"""Macro-behaviours: learned like an atomic action, planned with as one more action."""

from __future__ import annotations

import numpy as np
import pytest

from affexp import registry
from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.learning.classifiers import ConstantClassifier
from affexp.learning.model import ActionModel
from affexp.planning.goals import Goal
from affexp.sequences.macros import Macro, MacroPredictor, MacroSet, MacroSettings, frequent_behaviours, learn_macros

LAYOUT = FeatureLayout([
    Block("scan.mean", "scanner", (1, 2), 8.0),
    Block("encoder.translation", "encoders", (), 1.6),
    Block("encoder.rotation", "encoders", (), 3.2),
])
T, R = LAYOUT.index("encoder.translation"), LAYOUT.index("encoder.rotation")
ACTIONS = ("move-forward", "turn-left", "turn-right", "lift", "drop")


class LinePredictor:
    """Known prototypes: move-forward advances 0.3 m, the turns rotate by 0.5 rad, the rest do nothing."""

    actions = ACTIONS
    layout = LAYOUT

    def predict_action(self, action, entities):
        e = np.atleast_2d(entities)
        effects = np.zeros(e.shape)
        if action == "move-forward":
            effects[:, T] = 0.3
        elif action in ("turn-left", "turn-right"):
            effects[:, R] = 0.5 if action == "turn-left" else -0.5
        return np.zeros(len(e), dtype=np.int64), effects


def constant_macro(behaviour: str, effect: dict[int, float]) -> Macro:
    """A macro with one effect class whose prototype is ``effect`` (feature index -> value)."""
    idx = np.array(sorted(effect), dtype=np.int64)
    proto = np.array([[effect[i] for i in idx]])
    clf = ConstantClassifier().fit(np.zeros((1, 0)), np.array([0]))
    model = ActionModel(action=behaviour, relevant_effect=idx, relevant_entity=np.zeros(0, dtype=np.int64),
                        rows=np.array([0]), labels=np.array([0]), prototypes_mean=proto, prototypes_medoid=proto,
                        medoid_rows=np.array([0]), prototype_kind="mean", classifier=clf,
                        entity_weights=np.zeros(LAYOUT.n_features, dtype=np.float32))
    return Macro.from_model(model)


ADVANCE = {"name": "advance", "effect": [{"feature": "encoder.translation", "min": 0.85},
                                         {"feature": "encoder.rotation", "target": 0.0, "tolerance": 0.1}]}


@pytest.mark.parametrize("strategy", registry.available("planner"))
def test_a_macro_gives_a_plan_of_lower_depth(strategy):
    goal = Goal.from_config(ADVANCE, LAYOUT)
    planner = registry.build("planner", {"name": strategy, "max_depth": 4})
    start = np.zeros(LAYOUT.n_features)
    atomic = planner.plan(LinePredictor(), start, goal)
    assert atomic.found and atomic.actions == ["move-forward"] * 3

    macro = constant_macro("move-forward+move-forward+move-forward", {T: 0.9})
    model = MacroPredictor(LinePredictor(), [macro])
    assert model.actions == ACTIONS + ("macro:move-forward+move-forward+move-forward",)
    with_macro = planner.plan(model, start, goal)
    assert with_macro.found and with_macro.actions == ["macro:move-forward+move-forward+move-forward"]
    assert len(with_macro.steps) == 1 < len(atomic.steps)
    assert with_macro.nodes_expanded < atomic.nodes_expanded
    assert model.expand(with_macro.actions) == ["move-forward"] * 3
    np.testing.assert_allclose(with_macro.total_effect[T], 0.9)


def test_a_macro_that_cannot_help_changes_nothing():
    goal = Goal.from_config(ADVANCE, LAYOUT)
    planner = registry.build("planner", {"name": "bfs", "max_depth": 4})
    useless = constant_macro("turn-left+turn-left", {R: 1.0})
    plan = planner.plan(MacroPredictor(LinePredictor(), [useless]), np.zeros(LAYOUT.n_features), goal)
    assert plan.actions == ["move-forward"] * 3


def test_effect_bounds_cover_the_macros():
    macro = constant_macro("move-forward+move-forward+move-forward", {T: 0.9})
    low, high = MacroPredictor(LinePredictor(), [macro]).effect_bounds()
    assert high[T] >= 0.9 and low[T] <= 0.0
    assert high[R] == pytest.approx(3.2) and low[R] == pytest.approx(-3.2)  # the layout's, with no model bounds

    class Bounded(LinePredictor):
        def effect_bounds(self):
            low, high = np.zeros(LAYOUT.n_features), np.zeros(LAYOUT.n_features)
            high[T], low[R], high[R] = 0.3, -0.5, 0.5
            return low, high

    low, high = MacroPredictor(Bounded(), [macro]).effect_bounds()
    assert (high[T], low[R], high[R]) == (pytest.approx(0.9), -0.5, 0.5)  # widened only where the macro goes further


def test_macro_names_must_use_the_models_actions():
    with pytest.raises(ConfigError, match="does not have"):
        MacroPredictor(LinePredictor(), [constant_macro("fly+move-forward", {T: 1.0})])
    with pytest.raises(ConfigError, match="no macro"):
        MacroPredictor(LinePredictor(), []).expand(["macro:lift+drop"])


def test_frequent_behaviours_and_settings():
    names = ["a+b"] * 5 + ["c+d"] * 5 + ["e"] * 9 + ["f+g+h"] * 3
    s = MacroSettings(min_instances=4, max_macros=3, min_length=2)
    assert frequent_behaviours(names, s) == ["a+b", "c+d"]  # "e" is atomic, "f+g+h" too rare
    assert frequent_behaviours(names, MacroSettings(min_instances=3, max_macros=1)) == ["a+b"]
    assert MacroSettings.from_mapping({"min_instances": 2}).min_instances == 2
    with pytest.raises(ConfigError, match="unknown macro setting"):
        MacroSettings.from_mapping({"min_instance": 2})
    with pytest.raises(ConfigError, match="min_length"):
        MacroSettings.from_mapping({"min_length": 0})


def _sequence_instances(n: int = 24, seed: int = 0):
    """'move-forward+move-forward' advances 0.6 m unless a box is close ahead (scan.mean[0,0]
    small), then it is blocked at 0.05 m; 'lift+drop' (rarer) does nothing."""
    rng = np.random.default_rng(seed)
    ent = np.zeros((n, LAYOUT.n_features), dtype=np.float32)
    ent[:, 0] = rng.uniform(0.2, 3.0, n)
    ent[:, 1] = rng.uniform(0.0, 8.0, n)
    blocked = ent[:, 0] < 1.0
    eff = np.zeros_like(ent)
    eff[:, T] = np.where(blocked, 0.05, 0.6)
    eff[blocked, 0] = -0.05
    eff[~blocked, 0] = -0.6
    names = np.array(["move-forward+move-forward"] * n)
    names[-4:] = "lift+drop"
    return ent, eff, names, blocked


def _learn(ent, eff, names, seed=0):
    return learn_macros(ent, eff, names, LAYOUT, clusterer={"name": "kmeans", "n_clusters": 2},
                        classifier={"name": "svm"}, learn={"relieff": {"n_features": 2, "samples_per_class": 20}},
                        macro_settings=MacroSettings(min_instances=8), seed=seed)


def test_learned_macro_predicts_its_effect_classes(tmp_path):
    ent, eff, names, blocked = _sequence_instances()
    macros = _learn(ent, eff, names)
    assert macros.names == ("macro:move-forward+move-forward",)  # lift+drop: 4 < 8 instances
    m = macros.macros["macro:move-forward+move-forward"]
    assert m.actions == ("move-forward", "move-forward")
    assert m.model.n_classes == 2 and m.report["instances"] == 20
    assert T in m.model.relevant_effect and 0 in m.model.relevant_entity

    predictor = MacroPredictor(LinePredictor(), macros)
    probe = np.zeros((2, LAYOUT.n_features))
    probe[:, 0] = [0.4, 2.5]  # a close box / a clear front
    probe[:, 1] = 4.0
    ids, effects = predictor.predict_action("macro:move-forward+move-forward", probe)
    np.testing.assert_allclose(effects[:, T], [0.05, 0.6], atol=1e-6)
    assert ids[0] != ids[1]

    path = macros.save(tmp_path / "macros.affexp")
    again = MacroSet.load(path)
    assert again.hash == macros.hash and again.names == macros.names
    np.testing.assert_array_equal(MacroPredictor(LinePredictor(), again).predict_action(
        "macro:move-forward+move-forward", probe)[1], effects)


def test_macro_learning_is_deterministic():
    ent, eff, names, _ = _sequence_instances()
    assert _learn(ent, eff, names, seed=3).hash == _learn(ent, eff, names, seed=3).hash



def test_planner_macros_key_of_the_plan_stage(tmp_path):
    from affexp.stages.plan import plan

    macro = constant_macro("move-forward+move-forward+move-forward", {T: 0.9})
    path = MacroSet(LAYOUT, [macro]).save(tmp_path / "macros.affexp")
    start = np.zeros(LAYOUT.n_features)
    off = plan(LinePredictor(), start, ADVANCE, {"name": "bfs", "max_depth": 4, "macros": False})
    assert off.actions == ["move-forward"] * 3
    on = plan(LinePredictor(), start, ADVANCE, {"name": "best_first", "max_depth": 4, "macros": str(path)})
    assert on.actions == ["macro:move-forward+move-forward+move-forward"]
    given = plan(LinePredictor(), start, ADVANCE, {"name": "bfs", "max_depth": 4, "macros": True}, macros=[macro])
    assert given.actions == on.actions
    with pytest.raises(ConfigError, match="planner.macros=true needs learned macros"):
        plan(LinePredictor(), start, ADVANCE, {"name": "bfs", "max_depth": 4, "macros": True})
