"""The sequences stage's own rules: which plans of a scene count, and its settings."""

from __future__ import annotations

import pytest

from affexp.errors import ConfigError
from affexp.sequences.stage import SequenceSettings, minimal_plans

F, L, R, D = "move-forward", "turn-left", "turn-right", "drop"


def test_minimal_plans_drop_repeats_and_idle_actions():
    plans = [[F, F, F], [L, F, R], [F, F, F], [F, F, D, F], [F, F, F, D], [L, F, F, R], [D, L, F, R]]
    assert minimal_plans(plans) == [(F, F, F), (L, F, R)]
    assert minimal_plans([[L, F, F, R], [R, F, F, L]]) == [(L, F, F, R), (R, F, F, L)]
    assert minimal_plans([]) == []


def test_settings_are_checked():
    s = SequenceSettings.from_config({"alternatives": 2, "macros": {"min_instances": 4}})
    assert s.alternatives == 2 and s.macros.min_instances == 4 and s.reached == "executed"
    with pytest.raises(ConfigError, match="unknown sequences key"):
        SequenceSettings.from_config({"alternative": 2})
    with pytest.raises(ConfigError, match="sequences.alternatives"):
        SequenceSettings.from_config({"alternatives": 0})
    with pytest.raises(ConfigError, match="sequences.reached"):
        SequenceSettings.from_config({"reached": "hoped"})
    with pytest.raises(ConfigError, match="alternatives_depth"):
        SequenceSettings.from_config({"alternatives_depth": True})
