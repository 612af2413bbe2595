"""Looking around when no plan is found (``execute.look_around``), in the kinematic world.

A scripted predictor whose turns are known exactly pins down what a look does to the
search (the goal counts the turn already made) and to the execution (the looks run first
and are judged with the plan); a model learned in the kinematic world checks the results
fields through ``evaluate``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from affexp import registry
from affexp.errors import ConfigError
from affexp.execution.executor import Executor
from affexp.execution.looking import LOOK, look_around
from affexp.execution.replanning import make_replanner
from affexp.planning.goals import Goal
from affexp.stages.evaluate import evaluate
from affexp.types import ACTIONS, Scene

from execute_support import CLEAR, KINEMATIC, SMALL_SCAN, compose_cfg, scenario_file

EIGHTH = math.pi / 4


class RotationCounter:
    """Predicts each turn's 45 degrees exactly, and nothing for the other actions; the
    effect id is the encoder's reading in steps (eighths of a turn)."""

    actions = ACTIONS
    feature, steps, unit = "encoder.rotation", {"turn-left": EIGHTH, "turn-right": -EIGHTH}, EIGHTH

    def __init__(self, layout):
        self.layout = layout
        self.i = layout.index(self.feature)

    def predict_action(self, action, entities):
        e = np.atleast_2d(entities)
        eff = np.zeros_like(e, dtype=np.float64)
        eff[:, self.i] = self.steps.get(action, 0.0)
        return np.floor((e[:, self.i] + eff[:, self.i]) / self.unit + 0.5).astype(int), eff


#: Turn left by 135 degrees: three turns, one more than the searches below may plan.
TURNED = {"name": "turned", "effect": [{"feature": "encoder.rotation", "target": 3 * EIGHTH, "tolerance": 0.1}]}
SHALLOW = {"name": "bfs", "max_depth": 2}


def _simulator(name: str):
    if name == "dart":
        pytest.importorskip("affexp_dart")
        return registry.build("simulator", compose_cfg(["simulator=dart", *SMALL_SCAN,
                                                        "simulator.scanner.backend=analytic"]).simulator)
    return registry.build("simulator", {"name": "kinematic", "scanner": {"rows": 60, "cols": 60, "noise_sigma": 0.0}})


@pytest.fixture(params=["kinematic", pytest.param("dart", marks=pytest.mark.dart)])
def scripted(request):
    """The scripted predictor on a world (the DART one turns by physics, not by decree)."""
    sim = _simulator(request.param)
    ext = registry.build("features", {"name": "range_grid", "grid": [30, 30]})
    gt = sim.reset(Scene(), seed=0)
    ext.fit([sim.observe()])
    model = RotationCounter(ext.layout_)
    yield sim, ext, model, gt, ext.transform([sim.observe()])[0]
    sim.close()


def test_a_look_counts_towards_the_goal_and_runs_before_the_plan(scripted):
    sim, ext, model, gt, e0 = scripted
    search = make_replanner(model, TURNED, SHALLOW)
    assert not search(e0, np.zeros_like(e0)).found          # three turns: beyond depth 2
    executor = Executor(sim, ext, model, "next")
    looked, perceived = look_around(executor, search, e0, ["turn-left"])
    assert looked.actions == ["turn-left"] and looked.search.found
    assert looked.search.actions == ["turn-left", "turn-left"]  # the look's 45 degrees counted
    assert looked.achieved[model.i] == pytest.approx(EIGHTH, abs=0.02)
    shown = looked.plan(search(e0, np.zeros_like(e0)), perceived)
    assert shown.actions == ["turn-left"] * 3 and shown.effect_ids[0] == -1
    target = looked.goal(Goal.from_config(TURNED, model.layout))
    result = executor.run(looked.search, looked.entity, gt, goal=target, done=looked.steps)
    assert result.execution.actions == ("turn-left",) * 3 and result.monitor == [LOOK, "ok", "ok"]
    assert result.execution.final.robot_pose[2] == pytest.approx(3 * EIGHTH, abs=0.05)  # by ground truth


def test_looks_go_on_until_a_search_finds_a_plan_and_stop_there(scripted):
    sim, ext, model, gt, e0 = scripted
    search = make_replanner(model, TURNED, SHALLOW)
    looked, _ = look_around(Executor(sim, ext, model, "next"), search, e0,
                            ["turn-right", "turn-left+turn-left", "turn-left"])
    # right: 180 degrees to go, no plan; back and left: 45 degrees achieved, a plan: the last look is never made
    assert looked.actions == ["turn-right", "turn-left+turn-left"] and len(looked.searches) == 2
    assert looked.search.actions == ["turn-left", "turn-left"]


def test_no_plan_after_every_look_is_no_plan(scripted):
    sim, ext, model, gt, e0 = scripted
    far = {"name": "far", "effect": [{"feature": "encoder.translation", "target": 5.0}]}
    looked, _ = look_around(Executor(sim, ext, model, "next"), make_replanner(model, far, SHALLOW), e0,
                            ["turn-left", "turn-right+turn-right"])
    assert looked.actions == ["turn-left", "turn-right+turn-right"] and not looked.search.found
    assert looked.to_dict() == {"actions": ["turn-left", "turn-right+turn-right"], "searches": 2, "found": False,
                                "stopped": ""}


class Odometer(RotationCounter):
    """The same for each move-forward's 40 cm, on the translation encoder."""

    feature, steps, unit = "encoder.translation", {"move-forward": 0.4}, 0.4


def test_a_look_may_move_forward_and_the_goal_counts_the_distance_driven(scripted):
    sim, ext, _, gt, e0 = scripted
    model = Odometer(ext.layout_)
    ahead = {"name": "ahead", "effect": [{"feature": "encoder.translation", "target": 0.8, "tolerance": 0.1}]}
    search = make_replanner(model, ahead, {"name": "bfs", "max_depth": 1})
    assert not search(e0, np.zeros_like(e0)).found          # two moves: beyond depth 1
    executor = Executor(sim, ext, model, "next")
    looked, _ = look_around(executor, search, e0, ["move-forward"])
    assert looked.actions == ["move-forward"] and looked.search.actions == ["move-forward"]
    result = executor.run(looked.search, looked.entity, gt, goal=looked.goal(Goal.from_config(ahead, model.layout)),
                          done=looked.steps)
    assert result.execution.actions == ("move-forward",) * 2
    assert result.execution.final.robot_pose[0] == pytest.approx(0.8, abs=0.05)   # by ground truth


@pytest.mark.parametrize("max_actions, found", [(None, True), (2, True), (1, False)])
def test_a_plan_after_a_look_longer_than_the_limit_is_turned_down(scripted, max_actions, found):
    sim, ext, model, gt, e0 = scripted
    looked, _ = look_around(Executor(sim, ext, model, "next"), make_replanner(model, TURNED, SHALLOW), e0,
                            ["turn-left"], max_actions=max_actions)
    assert looked.search.found is found and looked.search.actions == (["turn-left"] * 2 if found else [])
    if not found:
        assert looked.search.stats["turned_down"] == ["turn-left", "turn-left"]


@pytest.mark.parametrize("skip_undo", [False, True])
def test_a_plan_that_starts_by_undoing_the_look_can_be_turned_down(scripted, skip_undo):
    sim, ext, model, gt, e0 = scripted
    half_turn = "+".join(["turn-left"] * 4)   # 180 degrees left: the goal (135) is one turn right of here
    looked, _ = look_around(Executor(sim, ext, model, "next"), make_replanner(model, TURNED, SHALLOW), e0,
                            [half_turn, "turn-right"], skip_undo=skip_undo)
    if skip_undo:   # "turn-right" undoes the look: the robot makes the next look, which reaches the goal
        assert looked.actions == [half_turn, "turn-right"] and looked.search.found and looked.search.actions == []
    else:
        assert looked.actions == [half_turn] and looked.search.actions == ["turn-right"]


@pytest.mark.parametrize("key, value", [("look_max_actions", 0), ("look_max_actions", "3"), ("look_skip_undo", "yes")])
def test_a_bad_look_limit_is_a_config_error(key, value):
    from affexp.execution.settings import ExecuteSettings

    with pytest.raises(ConfigError, match=f"execute.{key}"):
        ExecuteSettings.from_config({"look_around": ["turn-left"], key: value})


@pytest.mark.parametrize("looks", ["[drop]", "[turn-left+drop]", "turn-left"])
def test_a_look_that_is_not_a_turn_move_or_lift_is_a_config_error(kinematic, tmp_path, looks):
    _, model = kinematic
    c = compose_cfg([*KINEMATIC, f"execute.look_around={looks}"])
    with pytest.raises(ConfigError, match="execute.look_around"):
        evaluate(c, model, tmp_path, execute=True)


def test_evaluate_writes_the_looks_and_starts_plan_and_execution_with_them(kinematic, tmp_path):
    _, model = kinematic
    # nothing to approach: the first search finds no plan, so the robot looks around
    f = scenario_file(tmp_path, [{"name": "empty", "goal": "approach", "scene": CLEAR}])
    looks = ["turn-left", "turn-right+turn-right"]
    c = compose_cfg([*KINEMATIC, f"execute.scenarios={f}", "execute.look_around=[turn-left,turn-right+turn-right]"])
    (r,) = evaluate(c, model, tmp_path / "on", execute=True)["results"]
    done = r["looks"]["actions"]
    assert done == looks[:len(done)] and done and r["looks"]["searches"] == len(done)
    assert sum(r["expanded_per_depth"]) == r["nodes_expanded"]   # every search counted, per depth too
    if r["plan_found"]:   # a (false) plan from a later view: it starts with the looks, and so does the execution
        assert r["plan"][:len(done)] == done and r["predicted"][:len(done)] == [-1] * len(done)
        assert r["executed_actions"][:len(done)] == done and r["monitor"][:len(done)] == [LOOK] * len(done)
    else:
        assert done == looks and not r["executed"]
    (off,) = evaluate(compose_cfg([*KINEMATIC, f"execute.scenarios={f}", "execute.look_around=[]"]), model,
                      tmp_path / "off", execute=True)["results"]
    assert off["looks"] is None and not off["plan_found"]


def test_looks_stop_before_a_move_for_goals_not_in_look_forward_goals(kinematic, tmp_path):
    _, model = kinematic
    # nothing to approach and nothing to stack on: no plan from the start, so the robot looks
    f = scenario_file(tmp_path, [{"name": "approach", "goal": "approach", "scene": CLEAR},
                                 {"name": "stack", "goal": "stack", "scene": CLEAR}])
    c = compose_cfg([*KINEMATIC, f"execute.scenarios={f}", "execute.look_around=[move-forward,turn-left]",
                     "execute.look_forward_goals=[approach]", "execute.goal_looks=null"])
    approach, stack = evaluate(c, model, tmp_path, execute=True)["results"]
    assert approach["looks"]["actions"][0] == "move-forward"
    assert stack["looks"] is None   # the looks stop before the first that moves: here, before any


def test_goal_looks_replace_the_looks_for_the_goals_they_name(kinematic, tmp_path):
    from omegaconf import open_dict

    _, model = kinematic
    f = scenario_file(tmp_path, [{"name": "approach", "goal": "approach", "scene": CLEAR},
                                 {"name": "stack", "goal": "stack", "scene": CLEAR}])

    def with_looks(goal_looks):
        c = compose_cfg([*KINEMATIC, f"execute.scenarios={f}", "execute.look_around=[turn-left]",
                         "execute.look_forward_goals=[approach]"])
        with open_dict(c.execute):
            c.execute.goal_looks = goal_looks
        return c

    approach, stack = evaluate(with_looks({"stack": ["lift", "turn-right"]}), model, tmp_path, execute=True)["results"]
    assert approach["looks"]["actions"] == ["turn-left"]
    assert stack["looks"]["actions"][0] == "lift"       # not cut by look_forward_goals either
    for bad, match in [({"stak": ["lift"]}, r"execute.goal_looks names unknown goal\(s\) \['stak'\]"),
                       ({"stack": ["drop"]}, "execute.goal_looks.stack: 'drop' is not a look"),
                       ({"stack": "lift"}, "execute.goal_looks must map goal names to lists of looks")]:
        with pytest.raises(ConfigError, match=match):
            evaluate(with_looks(bad), model, tmp_path / "bad", execute=True)


def test_a_loaded_crane_stops_the_looks_before_one_that_moves(kinematic, tmp_path):
    from omegaconf import open_dict

    _, model = kinematic
    # nothing to stack on: no plan from the start, so the robot looks; one crane holds a 6 kg box (~59 N)
    load = {"shape": "box", "size": [0.15, 0.15, 0.15], "position": [0.0, 0.0], "mass": 6.0}
    f = scenario_file(tmp_path, [{"name": "empty", "goal": "stack", "scene": CLEAR},
                                 {"name": "loaded", "goal": "stack", "scene": {"objects": [], "crane_load": load}}])

    def run(limit, looks, out):
        c = compose_cfg([*KINEMATIC, f"execute.scenarios={f}", f"execute.look_forward_max_tension={limit}"])
        with open_dict(c.execute):
            c.execute.goal_looks = {"stack": looks}
        return evaluate(c, model, tmp_path / out, execute=True)["results"]

    empty, loaded = run(20.0, ["move-forward", "turn-left"], "move-first")
    assert empty["looks"]["actions"][0] == "move-forward"        # an empty magnet reads ~0 N: it moves
    assert loaded["looks"] is None and not loaded["plan_found"]   # the first look moves: no look at all
    assert loaded["final_state"]["robot"]["x"] == pytest.approx(0.0, abs=0.02)
    _, loaded = run(20.0, ["turn-left", "move-forward"], "turn-first")
    assert loaded["looks"]["actions"] == ["turn-left"]           # the turn, then it stops before the move
    _, loaded = run("null", ["move-forward", "turn-left"], "no-limit")
    assert loaded["looks"]["actions"][0] == "move-forward"
    with pytest.raises(ConfigError, match="execute.look_forward_max_tension must be a number >= 0"):
        run(-1, ["turn-left"], "bad")


def test_the_tension_limit_reads_the_rope_and_needs_it_among_the_features():
    from affexp.execution.settings import ExecuteSettings
    from affexp.features.layout import Block, FeatureLayout

    settings = ExecuteSettings.from_config({"look_forward_max_tension": 20})
    rope = FeatureLayout([Block("encoder.translation", "encoders", (), 1.6), Block("crane.tension", "crane", (), 70.0)])
    may_move = settings.may_move(rope)
    assert may_move(np.array([0.4, 0.3])) and not may_move(np.array([0.4, 58.9]))   # empty ~0 N, a 6 kg load
    assert ExecuteSettings.from_config({}).may_move(rope) is None
    with pytest.raises(ConfigError, match="execute.look_forward_max_tension reads crane.tension"):
        settings.may_move(FeatureLayout([Block("encoder.translation", "encoders", (), 1.6)]))
