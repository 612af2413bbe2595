"""Scenario files, the robustness-grid generator, goal lookup and the results format."""

from __future__ import annotations

import json

import math

import pytest

from affexp.errors import ConfigError, DataError
from affexp.execution.goal_files import GoalConfigs, available_goals
from affexp.execution.results import FIELDS, check_result, read_results, write_results
from affexp.execution.scenarios import Scenario, load_scenarios, parse_scenarios, robustness_grid
from affexp.execution.settings import ExecuteSettings
from affexp.types import Scene, SceneObject


def test_sample_plans_has_the_thesis_scenes_of_every_goal():
    scenarios = load_scenarios("sample_plans")
    by_goal: dict[str, list[Scenario]] = {}
    for s in scenarios:
        by_goal.setdefault(s.goal, []).append(s)
    assert {g: len(v) for g, v in by_goal.items()} == {"advance": 3, "approach": 3, "lift": 3, "stack": 4}
    assert sum(s.scene.crane_load is not None for s in by_goal["stack"]) == 3   # 7.3 a; 7.3 b starts empty
    assert any(s.expect_plan is False for s in by_goal["lift"])  # "no liftable object"


def test_sample_scenes_leave_the_robot_body_free():
    from affexp.simulators.kinematic import KinematicSimulator

    sim = KinematicSimulator(scanner={"rows": 10, "cols": 10})
    for s in load_scenarios("sample_plans"):
        sim.reset(s.scene, seed=0)    # an object overlapping the body (or another one) is refused


def test_robustness_grid_cells():
    cells = robustness_grid(size=0.15, spacing=0.10, x=(0.40, 0.60), y=(-0.10, 0.10))
    assert len(cells) == 9
    xs = sorted({c.meta["x"] for c in cells})
    ys = sorted({c.meta["y"] for c in cells})
    assert xs == pytest.approx([0.40, 0.50, 0.60]) and ys == pytest.approx([-0.10, 0.0, 0.10])
    first = cells[0]
    assert first.goal == "advance"
    assert first.meta["row"] == 0 and first.meta["col"] == 0 and first.meta["y"] == pytest.approx(0.10)
    cube = first.scene.objects[0]
    assert cube.shape == "box" and cube.size == (0.15, 0.15, 0.15)
    assert len({c.name for c in cells}) == 9


def test_generator_params_come_from_config_and_are_checked():
    cells = load_scenarios("robustness_grid", {"robustness_grid": {"x": [0.5, 0.5], "y": [0.0, 0.0], "mass": 3.0}})
    assert len(cells) == 1 and cells[0].scene.objects[0].mass == 3.0
    with pytest.raises(ConfigError, match="execute.generators.robustness_grid"):
        load_scenarios("robustness_grid", {"robustness_grid": {"spaceing": 0.1}})


def test_scenario_file_roundtrip(tmp_path):
    scene = Scene((SceneObject("sphere", (0.2,), (0.6, 0.0)),))
    data = {"scenarios": [Scenario("a", scene, "advance", True, {"k": 1}).to_dict(), {"scene": {}}]}
    p = tmp_path / "s.json"
    p.write_text(json.dumps(data))
    out = load_scenarios(str(p))
    assert out[0] == Scenario("a", scene, "advance", True, {"k": 1})
    assert out[1].name == "scenario-1" and out[1].goal is None and out[1].scene == Scene()
    y = tmp_path / "s.yaml"
    y.write_text("- name: b\n  goal: lift\n  scene: {objects: []}\n")
    assert load_scenarios(str(y))[0].goal == "lift"


@pytest.mark.parametrize("data, match", [
    ({"scenes": []}, "top-level 'scenarios:'"),
    ([], "non-empty list"),
    ([{"scene": {}, "goal": "advance", "colour": "red"}], "unknown key"),
    ([{"name": "a", "scene": {}}, {"name": "a", "scene": {}}], "unique"),
    ([{"scene": {}, "expect_plan": "yes"}], "expect_plan"),
])
def test_bad_scenario_files_are_one_line_errors(data, match):
    with pytest.raises(ConfigError, match=match):
        parse_scenarios(data)


def test_unknown_scenarios_name_lists_choices():
    with pytest.raises(ConfigError, match="sample_plans"):
        load_scenarios("no_such_file")


def test_broken_yaml_is_a_config_error(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("scenarios: [\n")
    with pytest.raises(ConfigError, match="not valid"):
        load_scenarios(str(p))


def test_goal_configs_from_packages_and_selected():
    assert {"advance", "approach", "lift", "stack"} <= set(available_goals())
    goals = GoalConfigs({"name": "advance", "effect": [{"feature": "encoder.translation", "target": 0.4}]})
    assert goals.get(None)["effect"][0]["target"] == 0.4        # the selected goal, with its overrides
    assert goals.get("advance")["effect"][0]["target"] == 0.4
    lift = goals.get("lift")
    assert lift["name"] == "lift" and "success" in lift
    with pytest.raises(ConfigError, match="available goals"):
        goals.get("fly")
    with pytest.raises(ConfigError, match="no goal is selected"):
        GoalConfigs(None).get(None)


def test_execute_settings_checked():
    s = ExecuteSettings.from_config({"scenarios": "sample_plans", "monitor": "all", "replan": True})
    assert s.monitor == "all" and s.replan and s.max_replans == 2
    for bad, match in [({"monitor": "some"}, "execute.monitor"), ({"max_replans": -1}, "max_replans"),
                       ({"replan": "yes"}, "execute.replan"), ({"colour": 1}, "unknown execute key"),
                       ({"monitor_slack": -0.1}, "monitor_slack"),
                       ({"monitor_slack": "some"}, "monitor_slack"),
                       ({"monitor_slack": {"stack": -1.5}}, "execute.monitor_slack.stack must be")]:
        with pytest.raises(ConfigError, match=match):
            ExecuteSettings.from_config(bad)
    per_goal = ExecuteSettings.from_config({"monitor_slack": {"approach": 0.1, "stack": 0}})
    per_goal.check_goal_names(["advance", "approach", "lift", "stack"])
    with pytest.raises(ConfigError, match=r"unknown goal\(s\) \['stak'\]; available goals: advance, approach"):
        ExecuteSettings.from_config({"monitor_slack": {"stak": 0.1}}).check_goal_names(["advance", "approach"])


def test_looks_that_move_forward_are_made_only_for_the_goals_named():
    looks = ["turn-left", "turn-right+turn-right", "turn-left+move-forward", "turn-left", "move-forward"]
    every = ExecuteSettings.from_config({"look_around": looks})
    assert every.looks_for("stack") == tuple(looks)
    some = ExecuteSettings.from_config({"look_around": looks, "look_forward_goals": ["lift"]})
    assert some.looks_for("lift") == tuple(looks)
    assert some.looks_for("stack") == ("turn-left", "turn-right+turn-right")
    with pytest.raises(ConfigError, match=r"execute.look_forward_goals names unknown goal\(s\) \['lfit'\]"):
        ExecuteSettings.from_config({"look_forward_goals": ["lfit"]}).check_goal_names(["lift", "stack"])
    with pytest.raises(ConfigError, match="execute.look_forward_goals must be a list of goal names"):
        ExecuteSettings.from_config({"look_forward_goals": [""]})


def test_results_file_checks(tmp_path):
    line = {k: None for k in FIELDS} | {"schema": 1}
    p = write_results(tmp_path / "results.jsonl", [line, line])
    assert read_results(p) == [line, line]
    with pytest.raises(DataError, match="lacks field"):
        check_result({"schema": 1})
    p.write_text(p.read_text() + "{not json\n")
    with pytest.raises(DataError, match="line 3"):
        read_results(p)
    with pytest.raises(DataError, match="does not exist"):
        read_results(tmp_path / "missing.jsonl")


def _line(name, goal, found, success, detections=(), expect=None, without=None):
    return {"name": name, "goal": goal, "plan_found": found, "plan": ["move-forward"] if found else [],
            "predicted": [0] if found else [], "executed": found, "monitor": ["ok"] if found else [],
            "detections": list(detections), "replans": 0, "success": success if found else None,
            "expect_plan": expect, "without_replan": without, "outcome": None}


def test_summary_metrics_and_table():
    from affexp.execution.report import format_results_table, summary_metrics

    d = {"after_step": 0}
    rs = [_line("a", "advance", True, True), _line("b", "advance", True, False, [d]),
          _line("c", "advance", True, True, [d]), _line("d", "lift", False, None, expect=False),
          _line("e", "lift", True, False)]
    m = summary_metrics(rs)
    assert m["advance/plan_found_rate"] == 1.0 and m["advance/success_rate"] == pytest.approx(2 / 3)
    assert (m["advance/monitor_detections"], m["advance/monitor_true_alarms"], m["advance/monitor_false_alarms"],
            m["advance/monitor_missed"]) == (2, 1, 1, 0)
    assert m["lift/plan_found_rate"] == 0.5 and m["lift/plan_expectation_rate"] == 1.0
    assert m["lift/monitor_missed"] == 1 and m["all/scenarios"] == 5
    # Without replanning the metric is still there, as NaN: every run has the same names.
    assert math.isnan(m["advance/success_rate_without_replan"]) and math.isnan(m["advance/plan_expectation_rate"])
    assert set(m) == set(summary_metrics(rs[:1]) | {k.replace("advance", g): 0 for k in summary_metrics(rs[:1])
                                                    for g in ("lift",)})
    table = format_results_table(rs).splitlines()
    assert table[0].split() == ["goal", "scene", "plan", "monitor", "success"]
    assert table[2].split() == ["advance", "a", "move-forward", "ok", "yes"]
    assert "no plan (expected)" in table[5] and table[3].split()[-2:] == ["failed", "no"]
    # The robot turned to look and still found nothing: the table says so.
    looked = {**rs[3], "looks": {"actions": ["turn-left", "turn-right+turn-right"], "searches": 2, "found": False}}
    assert format_results_table([looked]).splitlines()[2].split() == [
        "lift", "d", "-", "(looked:", "turn-left", "turn-right+turn-right)", "-", "no", "plan", "(expected)"]
