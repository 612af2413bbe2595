"""learn.mirror: what the robot sees in the mirrored world, and learning from it."""

from __future__ import annotations

import numpy as np
import pytest

from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.features.mirror import mirror, mirror_map
from affexp.features.range_grid import RangeGridExtractor
from affexp.data.matrix import read_block
from affexp.learning.mirror import counting_mirrors, mirror_action, with_mirrors
from affexp.learning.settings import LearnSettings
from affexp.simulators.kinematic import KinematicSimulator
from affexp.testing.learning import fit_synthetic, synthetic_relations, thesis_layout
from affexp.testing.mirror import mirrored_scene, perceive


@pytest.mark.parametrize("load", [False, True])
def test_the_mirror_of_a_view_is_the_view_of_the_mirrored_scene(load: bool) -> None:
    sim, ext = KinematicSimulator(scanner={"noise_sigma": 0.0}), RangeGridExtractor().fit(None)
    left, right = perceive(sim, ext, mirrored_scene(1, load)), perceive(sim, ext, mirrored_scene(-1, load))
    lay = ext.layout_
    mirrored = mirror(left, lay)
    for kind in ("scan.min", "scan.max", "scan.mean"):
        sl = lay.slice(kind)
        assert np.abs(left[sl] - right[sl]).max() > 0.1            # the two views differ ...
        assert np.abs(mirrored[sl] - right[sl]).max() < 0.02        # ... and the mirror is the other one
    for kind in ("scan.phi_hist", "scan.theta_hist"):
        sl = lay.slice(kind)
        assert np.abs(mirrored[sl] - right[sl]).mean() < 0.2 * np.abs(left[sl] - right[sl]).mean()
    np.testing.assert_allclose(mirror(mirrored, lay), left)     # the mirror of the mirror


def test_the_mirror_of_turning_left_is_turning_right_in_the_mirrored_scene() -> None:
    sim, ext = KinematicSimulator(scanner={"noise_sigma": 0.0}), RangeGridExtractor().fit(None)
    lay = ext.layout_
    left_turn = mirror(perceive(sim, ext, mirrored_scene(1), "turn-left"), lay)
    right_turn = perceive(sim, ext, mirrored_scene(-1), "turn-right")
    rotation = lay.index("encoder.rotation")
    assert right_turn[rotation] < -0.7 and left_turn[rotation] == pytest.approx(right_turn[rotation], abs=1e-3)
    sl = lay.slice("scan.min")
    assert np.abs(right_turn[sl]).max() > 0.1                     # the turn moved things in view
    assert np.abs(left_turn[sl] - right_turn[sl]).max() < 0.02


def test_theta_bins_swap_with_their_negated_longitude_and_unknown_kinds_fail() -> None:
    lay = FeatureLayout([Block("scan.theta_hist", "scanner", (1, 2, 4), 1.0),
                         Block("encoder.rotation", "encoders", (), 1.0)])
    perm, sign = mirror_map(lay)
    # cell (0,0) <- cell (0,1); bins centred on -180, -90, 0, 90: -90 <-> 90, -180 and 0 stay
    assert perm.tolist() == [4, 7, 6, 5, 0, 3, 2, 1, 8] and sign.tolist() == [1] * 8 + [-1]
    odd = FeatureLayout([Block("scan.colour", "scanner", (2, 2), 1.0)])
    with pytest.raises(ConfigError, match="'scan.colour' has no known left-right mirror.*learn.mirror=false"):
        mirror_map(odd)


def test_sequences_mirror_step_by_step_and_unknown_actions_fail_naming_them() -> None:
    assert mirror_action("turn-left+move-forward") == "turn-right+move-forward"
    assert mirror_action("lift") == "lift"
    with pytest.raises(ConfigError, match="action 'wave' has no known mirror"):
        LearnSettings.from_mapping({"mirror": ["turn-left", "wave"]})
    with pytest.raises(ConfigError, match="learn.mirror must be true, false or a list of actions"):
        LearnSettings.from_mapping({"mirror": "turn-left"})
    assert LearnSettings.from_mapping({"mirror": ["turn-left"]}).mirror == ("turn-left",)


def test_a_robot_that_only_turned_left_predicts_what_turning_right_does() -> None:
    layout = thesis_layout(grid=8, bins=3)
    d = synthetic_relations(layout, 24, seed=3)
    keep = d["actions"] != "turn-right"
    only_left = {k: (v[keep] if isinstance(v, np.ndarray) and len(v) == len(keep) else v) for k, v in d.items()}
    model = fit_synthetic(layout, only_left, {"mirror": True}, effect_predictor={"name": "neighbors"})
    assert "turn-right" in model.actions
    assert model.report["actions"]["turn-right"]["instances"] == int((d["actions"] == "turn-left").sum())
    # each left turn, mirrored, is a right turn the model has seen: its nearest instance is
    # that one, and the predicted effect is the mirror of the left turn's
    rows = np.flatnonzero(d["actions"] == "turn-left")[:5]
    entity, effect = mirror(d["entities"][rows], layout), mirror(d["effects"][rows], layout)
    _, predicted = model.predict_action_ranked("turn-right", entity, np.zeros(len(rows), dtype=int))
    rel = model["turn-right"].relevant_effect
    assert rel.size and layout.index("encoder.rotation") in rel
    np.testing.assert_allclose(predicted[:, rel], effect[:, rel], atol=1e-5)
    assert (predicted[:, layout.index("encoder.rotation")] < 0).all()
    without = fit_synthetic(layout, only_left, effect_predictor={"name": "neighbors"})
    assert "turn-right" not in without.actions
    # mirroring only the turns leaves the other actions' instances as they were
    turns = fit_synthetic(layout, only_left, {"mirror": ["turn-left"]}, effect_predictor={"name": "neighbors"})
    assert turns.report["actions"]["turn-right"]["instances"] == int((d["actions"] == "turn-left").sum())
    for action in ("move-forward", "lift", "drop"):
        assert turns.report["actions"][action]["instances"] == without.report["actions"][action]["instances"]
        assert model.report["actions"][action]["instances"] == 2 * without.report["actions"][action]["instances"]


def test_mirrors_do_not_count_as_experiences_in_the_class_size_settings() -> None:
    layout = thesis_layout(grid=8, bins=3)
    d = synthetic_relations(layout, 24, seed=3)
    settings = LearnSettings.from_mapping({"min_class_size": 5, "instances_per_class": 4})
    entities, effects, actions, mirrored = with_mirrors(d["entities"], d["effects"], d["actions"], layout, True)
    rows = np.flatnonzero(actions == "lift")
    assert len(rows) == 2 * int((d["actions"] == "lift").sum()) and mirrored[rows].sum() == len(rows) // 2
    counted = counting_mirrors(settings, rows, mirrored)
    assert (counted.min_class_size, counted.instances_per_class) == (10, 8)
    np.testing.assert_allclose(read_block(effects, rows[mirrored[rows]][:3]),
                               mirror(d["effects"][rows[~mirrored[rows]][:3]], layout))
    assert counting_mirrors(settings, rows[~mirrored[rows]], mirrored) is settings


def test_a_mirrored_name_longer_than_every_name_in_the_dataset_is_kept_whole() -> None:
    layout = FeatureLayout([Block("encoder.rotation", "encoders", (), 1.0)])
    x = np.array([[0.5], [0.1]], dtype=np.float32)
    entities, _, actions, mirrored = with_mirrors(x, x, np.array(["turn-left", "lift"]), layout, ["turn-left"])
    assert actions.tolist() == ["turn-left", "lift", "turn-right"] and mirrored.tolist() == [False, False, True]
    np.testing.assert_allclose(read_block(entities, [2, 0]), [[-0.5], [0.5]])
    # a listed action the dataset lacks (a collection without sequence behaviours) is skipped
    _, _, actions, mirrored = with_mirrors(x, x, np.array(["lift", "lift"]), layout, ["turn-left+move-forward"])
    assert actions.tolist() == ["lift", "lift"] and not mirrored.any()
