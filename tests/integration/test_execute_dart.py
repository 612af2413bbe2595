"""Execution in the DART world (marked ``dart``): the issue's acceptance tests.

A clear-scene advance and a centred-box lift reach their ground-truth criteria, the monitor
flags a world changed between planning and execution, replanning recovers, and the thesis'
method plans around a box dead ahead (figure 7.2 b).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from affexp import registry
from affexp.execution.executor import Executor
from affexp.execution.goal_files import GoalConfigs
from affexp.execution.outcomes import SuccessCriteria, judge
from affexp.execution.replanning import make_replanner
from affexp.execution.results import FIELDS
from affexp.stages.evaluate import evaluate
from affexp.simulators.behaviours import expand
from affexp.stages.plan import plan as plan_stage
from affexp.types import Scene, SceneObject

from execute_support import CENTRED_BOX, CLEAR, SMALL_SCAN, collected, compose_cfg, fitted, scenario_file

# ------------------------------------------------------------- the DART world
# One DART collection of the thesis' size (1 000 settings, its one-object sampler) at a
# 90 x 90 scan with the analytic ray caster, learned twice: by the thesis' method (20 effect
# classes, depth 5; figure 7.2 b is its result) and by affexp's default learning and
# planning, for the executor tests. Collecting is most of the cost (about 170 of 270 s on two
# cores), so the two models share it (a 300-setting collection of affexp's own sampler cost
# ~150 s more).
DART_THESIS = ["method=thesis", "simulator=dart", *SMALL_SCAN, "collect.settings=1000", "collect.workers=2",
               "collect.record_interactions=0", "planner.max_depth=5"]
DART = ["simulator=dart", *SMALL_SCAN, "simulator.scanner.backend=analytic",
        # a detour around an obstacle (turn, forward, turn back, forward) takes 4 actions
        "planner.max_depth=4"]


@pytest.fixture(scope="session")
def dart_dataset(tmp_path_factory):
    pytest.importorskip("affexp_dart")
    return collected(compose_cfg(DART_THESIS), tmp_path_factory.mktemp("dart-data"))


@pytest.fixture(scope="session")
def dart(dart_dataset, tmp_path_factory):
    """affexp's default learning, on the thesis' sampler's data (so without the sequence
    behaviours its own sampler adds: five actions, as in the thesis)."""
    cfg = compose_cfg(DART)
    return cfg, fitted(cfg, dart_dataset, tmp_path_factory.mktemp("dart-model"))


def _dart_eval(dart, tmp_path, scenarios, *extra):
    cfg, model = dart
    c = compose_cfg([*DART, f"execute.scenarios={scenario_file(tmp_path, scenarios)}", *extra])
    return evaluate(c, model, tmp_path, execute=True)["results"]


@pytest.mark.dart
def test_dart_clear_advance_and_centred_lift_reach_ground_truth(dart, tmp_path):
    advance, lift = _dart_eval(dart, tmp_path, [{"name": "clear", "goal": "advance", "scene": CLEAR},
                                                {"name": "centred", "goal": "lift", "scene": CENTRED_BOX}])
    assert set(FIELDS) <= set(advance)
    assert advance["plan_found"] and advance["success"] is True, advance["outcome"]
    assert lift["plan_found"] and lift["plan"][-1] == "lift"
    assert lift["success"] is True, lift["outcome"]
    assert lift["final_state"]["held"] == 0


def _plan_then_change(dart, goal: str, planned: Scene, actual: Scene, replan: bool):
    """Plan in ``planned``, then execute (monitor ``all``) in ``actual``: the world changed."""
    cfg, model = dart
    sim = registry.build("simulator", cfg.simulator)
    ext = registry.build("features", cfg.features)
    goal_cfg = GoalConfigs(cfg.goal).get(goal)
    try:
        sim.reset(planned, seed=1)
        obs = sim.observe()
        e0 = ext.fit([obs]).transform([obs])[0]
        plan = plan_stage(model, e0, goal_cfg, cfg.planner)
        assert plan.found, f"no {goal} plan in the planning scene"
        gt = sim.reset(actual, seed=1)
        replanner = make_replanner(model, goal_cfg, cfg.planner) if replan else None
        result = Executor(sim, ext, model, "all", max_replans=2).run(plan, e0, gt, replanner=replanner)
    finally:
        sim.close()
    return plan, result, judge(SuccessCriteria.from_config(goal_cfg["success"], goal), result.execution)


@pytest.mark.dart
def test_dart_monitor_flags_a_moved_box(dart):
    centred = Scene.from_dict(CENTRED_BOX)
    moved = Scene((SceneObject("box", (0.15, 0.15, 0.15), (0.74, 0.0), mass=6.0),))  # 40 cm further away
    plan, plain, outcome = _plan_then_change(dart, "lift", centred, moved, replan=False)
    assert plan.actions[-1] == "lift"
    assert plain.detections and "failed" in plain.monitor, "the monitor missed the moved box"
    assert not outcome.success and outcome.reason == "the magnet holds nothing"
    _, again, _ = _plan_then_change(dart, "lift", centred, moved, replan=True)
    assert again.replans >= 1
    assert len(again.plans) == again.replans + 1


@pytest.mark.dart
def test_dart_replanning_recovers_when_a_sphere_rolled_into_the_path(dart):
    sphere = Scene((SceneObject("sphere", (0.20,), (0.70, 0.0), mass=1.0),))
    plan, plain, _ = _plan_then_change(dart, "advance", Scene(), sphere, replan=False)
    assert expand(plan.actions) == ["move-forward"] * 3
    assert plain.detections, "the monitor missed the sphere"
    _, again, outcome = _plan_then_change(dart, "advance", Scene(), sphere, replan=True)
    assert again.replans >= 1
    assert outcome.success, (again.execution.actions, outcome.reason)
    # the replans knew the distance already covered: the robot did not drive 1.2 m more
    assert outcome.measures["forward"] < 1.2 + 2 * 0.4


@pytest.mark.dart
def test_dart_evaluate_with_replanning_reports_both_ways(dart, tmp_path):
    # Two scenes the model plans for (advance in the clear, lift of the box under
    # the magnet); whether the monitor then detects anything is up to the physics.
    clear, lifted = _dart_eval(dart, tmp_path, [{"name": "clear", "goal": "advance", "scene": CLEAR},
                                                {"name": "box", "goal": "lift", "scene": CENTRED_BOX}],
                               "execute.replan=true")
    for r in (clear, lifted):
        base = r["without_replan"]
        assert base is not None and base["replans"] == 0 and base["executed"], (r["name"], r["plan_message"])
        assert base["executed_actions"] == r["plan"]  # the thesis' run: the plan, to its end
    if not clear["without_replan"]["detections"]:  # nothing to replan: one run, reported twice
        assert clear["replans"] == 0
        assert {k: clear[k] for k in clear["without_replan"]} == clear["without_replan"]
    if lifted["without_replan"]["detections"]:
        assert lifted["replans"] >= 1 and len(lifted["replan_plans"]) == lifted["replans"]
        assert lifted["executed_actions"][0] == lifted["plan"][0]
    assert math.isfinite(lifted["timings"]["total_s"])


@pytest.mark.dart
def test_dart_lift_goal_finds_no_plan_without_an_object(dart):
    """Thesis 7.3.1: 'In the absence of a liftable object the robot fails to find a plan'."""
    cfg, model = dart
    sim = registry.build("simulator", cfg.simulator)
    ext = registry.build("features", cfg.features)
    try:
        sim.reset(Scene(), seed=2)
        obs = sim.observe()
        entity = ext.fit([obs]).transform([obs])[0]
    finally:
        sim.close()
    lift = plan_stage(model, entity, GoalConfigs(cfg.goal).get("lift"), cfg.planner)
    assert not lift.found and lift.steps == ()
    advance = plan_stage(model, entity, GoalConfigs(cfg.goal).get("advance"), cfg.planner)
    assert advance.found and expand(advance.actions) == ["move-forward"] * 3


# The thesis' own method plans around a box dead ahead (figure 7.2 b is its result);
# method=affexp's advance plans are judged on the scene benchmark's box-ahead scenes
# instead (docs/science.md).
@pytest.fixture(scope="session")
def dart_thesis(dart_dataset, tmp_path_factory):
    cfg = compose_cfg(DART_THESIS)
    return cfg, fitted(cfg, dart_dataset, tmp_path_factory.mktemp("dart-thesis-model"))


@pytest.mark.dart
def test_dart_advance_with_a_box_dead_ahead_goes_around_or_lifts(dart_thesis):
    """Thesis 7.3.1, figure 7.2 (b): with a box blocking the way the plan clears the front first."""
    cfg, model = dart_thesis
    sim = registry.build("simulator", cfg.simulator)
    ext = registry.build("features", cfg.features)
    boxed = Scene((SceneObject("box", (0.15, 0.15, 0.15), (0.90, 0.0), mass=6.0),))
    try:
        sim.reset(boxed, seed=3)
        obs = sim.observe()
        entity = ext.fit([obs]).transform([obs])[0]
    finally:
        sim.close()
    advance = plan_stage(model, entity, GoalConfigs(cfg.goal).get("advance"), cfg.planner)
    assert advance.found, "no advance plan with a box ahead"
    assert advance.actions != ["move-forward"] * 3, "the plan drives into the box"
    assert {"turn-left", "turn-right", "lift"} & set(advance.actions)
