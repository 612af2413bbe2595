"""Goals: the three forms of thesis 7.1, tolerances, reductions, errors, and the four configs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.planning import EffectId, Goal, StepBounds, Term

CONF = Path(__file__).resolve().parents[2] / "conf" / "goal"


@pytest.fixture()
def layout() -> FeatureLayout:
    # 0..8: scan.mean 3x3, 9: translation, 10: rotation, 11: tension
    return FeatureLayout([
        Block("scan.mean", "scanner", (3, 3), 8.0),
        Block("encoder.translation", "encoders", (), 1.6),
        Block("encoder.rotation", "encoders", (), math.pi / 4),
        Block("crane.tension", "crane", (), 20.0),
    ])


def full_layout() -> FeatureLayout:
    """The real feature layout's names and scales (values do not matter here)."""
    return FeatureLayout([
        Block("scan.min", "scanner", (30, 30), 8.0),
        Block("scan.max", "scanner", (30, 30), 8.0),
        Block("scan.mean", "scanner", (30, 30), 8.0),
        Block("scan.phi_hist", "scanner", (30, 30, 18), 1.0),
        Block("scan.theta_hist", "scanner", (30, 30, 18), 1.0),
        Block("encoder.translation", "encoders", (), 1.6),
        Block("encoder.rotation", "encoders", (), math.pi / 4),
        Block("crane.tension", "crane", (), 20.0),
    ])


def test_default_tolerance_is_five_percent_of_max_change(layout):
    goal = Goal(layout, effect=[Term("encoder.translation", target=1.2)])
    ent = np.zeros((3, layout.n_features))
    eff = np.zeros((3, layout.n_features))
    eff[:, 9] = [1.2 + 0.079, 1.2 - 0.081, 1.2 + 0.081]   # tolerance 0.08 m
    assert goal.satisfied(ent, eff).tolist() == [True, False, False]


def test_explicit_tolerance_and_inclusive_bounds(layout):
    goal = Goal(layout, effect=[Term("encoder.rotation", target=0.0, tolerance=0.5)],
                entity=[Term("crane.tension", min=5.0, max=10.0)])
    ent = np.zeros((4, layout.n_features))
    eff = np.zeros((4, layout.n_features))
    eff[:, 10] = [0.5, 0.5, -0.6, 0.0]
    ent[:, 11] = [5.0, 10.0, 7.0, 10.5]
    assert goal.satisfied(ent, eff).tolist() == [True, True, False, False]


def test_effect_terms_read_effects_and_entity_terms_read_entities(layout):
    goal = Goal(layout, effect=[Term("crane.tension", min=4.0)])
    ent = np.full((1, layout.n_features), 9.0)
    assert not goal.satisfied(ent, np.zeros((1, layout.n_features)))[0]
    goal = Goal(layout, entity=[Term("crane.tension", min=4.0)])
    assert goal.satisfied(ent, np.zeros((1, layout.n_features)))[0]


def test_pattern_reductions(layout):
    ent = np.zeros((1, layout.n_features))
    ent[0, :9] = [1, 2, 3, 4, 5, 6, 7, 8, 9]            # scan.mean rows 0..2
    zero = np.zeros((1, layout.n_features))
    block = "scan.mean[1:3,0:2]"                         # cells 4, 5, 7, 8
    for reduce, bound, expected in [("mean", 6.0, True), ("mean", 5.9, False), ("max", 8.0, True),
                                    ("max", 7.9, False), ("min", 4.0, True), ("all", 7.9, False)]:
        goal = Goal(layout, entity=[Term(block, max=bound, reduce=reduce)])
        assert bool(goal.satisfied(ent, zero)[0]) is expected, (reduce, bound)
    goal = Goal(layout, entity=[Term(block, min=3.9, reduce="all")])
    assert goal.satisfied(ent, zero)[0]


def test_distance_is_zero_exactly_when_satisfied_and_counts_tolerances(layout):
    goal = Goal(layout, effect=[Term("encoder.translation", target=1.2), Term("encoder.rotation", target=0.0)])
    ent = np.zeros((3, layout.n_features))
    eff = np.zeros((3, layout.n_features))
    eff[:, 9] = [1.2, 1.4, 1.25]
    eff[:, 10] = [0.0, 0.0, -math.pi / 4]
    tol_rot = 0.05 * math.pi / 4
    d = goal.distance(ent, eff)
    assert d[0] == 0.0
    assert d[1] == pytest.approx((1.4 - 1.28) / 0.08)
    assert d[2] == pytest.approx((math.pi / 4 - tol_rot) / tol_rot)
    assert goal.satisfied(ent, eff).tolist() == [True, False, False]
    # error measures from the targets: 1.25 is 0.05/0.08 tolerances off
    e = goal.error(ent, eff)
    assert e[0] == pytest.approx(0.0) and e[2] == pytest.approx(0.05 / 0.08 + math.pi / 4 / tol_rot)


def test_compact_effects_give_the_same_answers(layout):
    goal = Goal(layout, effect=[Term("crane.tension", min=1.0), Term("scan.mean[0,0:2]", reduce="mean", max=-1.0)])
    rng = np.random.default_rng(0)
    eff = rng.normal(size=(20, layout.n_features)) * 2
    ent = rng.normal(size=(20, layout.n_features))
    compact = eff[:, goal.effect_index]
    assert goal.effect_index.tolist() == [0, 1, 11]
    for method in (goal.satisfied, goal.distance, goal.error):
        np.testing.assert_array_equal(method(ent, eff), method(ent, compact))


def test_effect_id_goal_needs_the_last_action_and_id(layout):
    goal = Goal(layout, effect_id=EffectId("lift", 3))
    ent = np.zeros((3, layout.n_features))
    assert goal.satisfied(ent, ent, "lift", np.array([3, 2, 3])).tolist() == [True, False, True]
    assert goal.satisfied(ent, ent, "drop", np.array([3, 3, 3])).tolist() == [False] * 3
    assert goal.satisfied(ent, ent).tolist() == [False] * 3          # the start node has no last step
    assert goal.distance(ent, ent, "lift", np.array([3, 2, 3])).tolist() == [0.0, 1.0, 0.0]


def test_steps_needed_is_a_step_count_lower_bound(layout):
    goal = Goal(layout, effect=[Term("encoder.translation", target=1.2)])
    low, high = np.zeros(layout.n_features), np.zeros(layout.n_features)
    high[9] = 0.4
    bounds = StepBounds(low, high)
    ent = np.zeros((4, layout.n_features))
    eff = np.zeros((4, layout.n_features))
    eff[:, 9] = [0.0, 0.4, 1.1, 1.2]
    # 1.12 m to go at 0.4 m a step -> 3; 0.72 -> 2; 0.02 -> 1; satisfied -> 0
    assert goal.steps_needed(ent, eff, bounds).tolist() == [3.0, 2.0, 1.0, 0.0]
    eff[:, 9] = 2.0                                                    # too far: nothing decreases it
    assert np.isinf(goal.steps_needed(ent, eff, bounds)).all()
    mean_goal = Goal(layout, entity=[Term("scan.mean[0,0:2]", reduce="mean", max=1.0)])
    low[:2] = [-1.0, 0.0]                                              # the mean drops <= 0.5 a step
    ent[:, :2] = 3.0
    assert mean_goal.steps_needed(ent, eff, StepBounds(low, high)).tolist() == [4.0] * 4


def test_from_config_keeps_description_and_success(layout):
    from omegaconf import OmegaConf

    cfg = OmegaConf.create({
        "name": "go", "description": "drive", "success": {"min_forward_displacement": 1.0},
        "effect": [{"feature": "encoder.translation", "target": 1.2}], "entity": [], "effect_id": None,
    })
    goal = Goal.from_config(cfg, layout)
    assert (goal.name, goal.description, goal.success) == ("go", "drive", {"min_forward_displacement": 1.0})
    goal = Goal.from_config({"effect_id": {"action": "lift", "id": 2}}, layout)
    assert goal.effect_id == EffectId("lift", 2)


@pytest.mark.parametrize("cfg, message", [
    ({"effect": [{"feature": "encoder.speed", "target": 1}]}, "unknown feature 'encoder.speed'"),
    ({"effect": [], "entity": []}, "is empty"),
    ({"effect": [{"feature": "crane.tension", "target": 1, "tolerance": 0}]}, "must be > 0"),
    ({"effect": [{"feature": "crane.tension", "target": 1, "tolerance": -2}]}, "must be > 0"),
    ({"effect": [{"feature": "crane.tension", "target": 1, "tol": 2}]}, "unknown key(s) ['tol']"),
    ({"effects": []}, "unknown key(s) ['effects']"),
    ({"effect": [{"feature": "crane.tension", "target": 1, "min": 0}]}, "not both"),
    ({"effect": [{"feature": "crane.tension"}]}, "needs a target or a min/max"),
    ({"effect": [{"feature": "crane.tension", "min": 1, "tolerance": 1}]}, "tolerance goes with target"),
    ({"effect": [{"feature": "crane.tension", "min": 2, "max": 1}]}, "min 2.0 > max 1.0"),
    ({"entity": [{"feature": "scan.mean[0:2,0:2]", "max": 1}]}, "say how to combine them"),
    ({"entity": [{"feature": "scan.mean[0:2,0:2]", "max": 1, "reduce": "median"}]}, "reduce 'median'"),
    ({"entity": [{"feature": "crane.tension", "max": "high"}]}, "must be a number"),
    ({"effect_id": {"action": "lift"}}, "effect_id must be"),
    ({"effect_id": {"action": "lift", "id": -1}}, "non-negative integer"),
])
def test_bad_goals_are_one_line_config_errors(layout, cfg, message):
    with pytest.raises(ConfigError) as err:
        Goal.from_config(cfg, layout)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("name", ["advance", "approach", "lift", "stack"])
def test_thesis_goal_configs_load_and_mean_what_they_say(name):
    layout = full_layout()
    cfg = yaml.safe_load((CONF / f"{name}.yaml").read_text())
    goal = Goal.from_config(cfg, layout)
    assert goal.name == name and goal.description and goal.success
    f = layout.n_features
    start = np.full((1, f), 8.0)                       # nothing in view
    start[0, layout.indices("encoder.*")] = 0.0
    start[0, layout.index("crane.tension")] = 0.0
    zero = np.zeros((1, f))
    assert not goal.satisfied(start, zero)[0], "no thesis goal holds before acting"
    ent, eff = start.copy(), zero.copy()
    if name == "advance":
        eff[0, layout.index("encoder.translation")] = 3 * 0.4
    elif name == "approach":   # DART: a box 20 cm ahead brings the closest cell 0.24 m nearer
        eff[0, layout.indices("scan.min[22:24,14:16]")] = -0.24
    elif name == "lift":
        eff[0, layout.index("crane.tension")] = 9.8
    else:   # DART: 0.17-0.22 m over a stack of two boxes under the magnet, >= 0.27 m over one box
        ent[0, layout.indices("scan.mean[24:29,12:18]")] = 0.20
        start[0, layout.indices("scan.mean[24:29,12:18]")] = 0.28
        assert not goal.satisfied(start, zero)[0], "a single box under the magnet is no stack"
    assert goal.satisfied(ent + eff, eff)[0]


@pytest.mark.parametrize("name", ["advance", "approach", "lift", "stack"])
def test_goal_group_composes_with_hydra(name):
    from hydra import compose, initialize_config_module

    with initialize_config_module("affexp.conf", version_base=None):
        cfg = compose("config", overrides=["simulator=kinematic", f"goal={name}"])
    assert Goal.from_config(cfg.goal, full_layout()).name == name
