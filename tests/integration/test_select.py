"""``execute.select``: running some scenarios of a set again gives what the whole set gave them.

A selected scenario keeps its index in the set, so its simulator seed and with it its
result are those of a run over the whole set: a user can rerun the scenes that failed, or
measure a change only where it can act, and compare line for line.
"""

from __future__ import annotations

import pytest

from affexp.errors import ConfigError
from affexp.stages.evaluate import evaluate

from execute_support import CENTRED_BOX, CLEAR, KINEMATIC, compose_cfg, scenario_file

SCENES = [
    {"name": "approach/clear", "goal": "approach", "scene": CLEAR},
    {"name": "lift/centred", "goal": "lift", "scene": CENTRED_BOX},
    {"name": "approach/centred", "goal": "approach", "scene": CENTRED_BOX},
    {"name": "advance/clear", "goal": "advance", "scene": CLEAR},
]


def _comparable(result: dict) -> dict:
    return {k: v for k, v in result.items() if k not in ("timings",)}


def test_selected_scenarios_keep_their_index_seed_and_result(kinematic, tmp_path):
    _, model = kinematic
    f = scenario_file(tmp_path, SCENES)
    whole = evaluate(compose_cfg([*KINEMATIC, f"execute.scenarios={f}", "seed=3"]), model, tmp_path / "all")["results"]
    some = evaluate(compose_cfg([*KINEMATIC, f"execute.scenarios={f}", "seed=3", "execute.select=[*/centred]"]),
                    model, tmp_path / "some")["results"]
    assert [r["name"] for r in some] == ["lift/centred", "approach/centred"]
    assert [r["index"] for r in some] == [1, 2]
    assert [_comparable(r) for r in some] == [_comparable(whole[1]), _comparable(whole[2])]


def test_a_pattern_that_matches_nothing_is_a_one_line_error_naming_scenarios(kinematic, tmp_path):
    _, model = kinematic
    f = scenario_file(tmp_path, SCENES)
    with pytest.raises(ConfigError, match=r"execute.select: 'stack/\*' matches no scenario.*approach/clear") as e:
        evaluate(compose_cfg([*KINEMATIC, f"execute.scenarios={f}", "execute.select=[stack/*]"]), model, tmp_path)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("value", ["[]", "lift/centred"])
def test_an_empty_selection_runs_everything_and_one_name_may_be_given_alone(kinematic, tmp_path, value):
    _, model = kinematic
    f = scenario_file(tmp_path, SCENES)
    results = evaluate(compose_cfg([*KINEMATIC, f"execute.scenarios={f}", f"execute.select={value}"]), model,
                       tmp_path, execute=False)["results"]
    assert [r["name"] for r in results] == ([s["name"] for s in SCENES] if value == "[]" else ["lift/centred"])
