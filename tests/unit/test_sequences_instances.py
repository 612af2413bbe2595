"""Sequence relation instances: executed plans stored in the atomic dataset format."""

from __future__ import annotations

import numpy as np
import pytest

from affexp.data.dataset import Dataset
from affexp.errors import ConfigError
from affexp.features.layout import Block, FeatureLayout
from affexp.sequences.instances import SequenceInstance, behaviour_counts, write_sequence_dataset
from affexp.sequences.naming import behaviour_name, is_macro, macro_name, parse_behaviour
from affexp.types import Scene, SceneObject

LAYOUT = FeatureLayout([
    Block("scan.mean", "scanner", (2, 2), 8.0),
    Block("encoder.translation", "encoders", (), 1.6),
    Block("encoder.rotation", "encoders", (), 3.2),
])


def _instance(i: int, actions: tuple[str, ...], success: bool = True) -> SequenceInstance:
    rng = np.random.default_rng(i)
    before = rng.uniform(0, 4, LAYOUT.n_features).astype(np.float32)
    after = before + np.float32(0.25) * (i + 1)
    scene = Scene((SceneObject("box", (0.15, 0.15, 0.15), (0.5 + 0.1 * i, 0.0)),))
    return SequenceInstance(scenario=f"grid/{i}", goal="advance", scene=scene, actions=actions, entity=before,
                            entity_after=after, success=success, final_state={"robot": {"x": 0.1 * i}},
                            seed=i, info={"plan": list(actions)})


def test_naming_round_trip():
    assert behaviour_name(["turn-left", "move-forward"]) == "turn-left+move-forward"
    assert parse_behaviour("turn-left+move-forward") == ("turn-left", "move-forward")
    assert macro_name(("lift", "move-forward")) == "macro:lift+move-forward"
    assert behaviour_name("macro:lift+move-forward") == "lift+move-forward"
    assert is_macro("macro:lift+move-forward") and not is_macro("lift")
    with pytest.raises(ConfigError, match="at least one action"):
        behaviour_name([])
    with pytest.raises(ConfigError, match="expand macros first"):
        behaviour_name(["macro:lift+drop", "drop"])
    # a collected sequence behaviour in a plan stands for its actions
    assert behaviour_name(["turn-left+move-forward", "lift"]) == "turn-left+move-forward+lift"


def test_executed_plans_are_written_as_instances(tmp_path):
    insts = [_instance(0, ("move-forward", "move-forward")), _instance(1, ("lift", "move-forward"), False),
             _instance(2, ("move-forward", "move-forward"))]
    ds = write_sequence_dataset(tmp_path / "seq", insts, LAYOUT, extra={"run": "test"})
    again = Dataset.load(tmp_path / "seq")
    assert again.hash == ds.hash
    assert list(again.actions) == ["move-forward+move-forward", "lift+move-forward", "move-forward+move-forward"]
    for i, inst in enumerate(insts):
        np.testing.assert_array_equal(again.entities[i], inst.entity)
        np.testing.assert_allclose(again.effects[i], np.float32(0.25) * (i + 1), rtol=1e-6)
    assert again.outcomes[1]["success"] is False
    assert again.outcomes[1]["scenario"] == "grid/1"
    assert again.outcomes[2]["final_state"] == {"robot": {"x": 0.2}}
    assert again.scenes[2] == insts[2].scene
    assert again.manifest["source"] == "executed-plans" and again.manifest["run"] == "test"
    assert behaviour_counts(again) == {"move-forward+move-forward": 2, "lift+move-forward": 1}


def test_same_instances_give_the_same_dataset(tmp_path):
    insts = [_instance(i, ("turn-left", "move-forward")) for i in range(3)]
    a = write_sequence_dataset(tmp_path / "a", insts, LAYOUT)
    b = write_sequence_dataset(tmp_path / "b", insts, LAYOUT)
    assert a.hash == b.hash


def test_bad_instances_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="no executed plans"):
        write_sequence_dataset(tmp_path / "x", [], LAYOUT)
    short = _instance(0, ("drop",))
    short = SequenceInstance(**{**short.__dict__, "entity": short.entity[:3]})
    with pytest.raises(ConfigError, match="features"):
        write_sequence_dataset(tmp_path / "x", [short], LAYOUT)
