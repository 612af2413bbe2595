"""Execution, monitoring, replanning and evaluation, end to end, in the kinematic world.

Two kinds of tests (the DART world's are in ``test_execute_dart.py``):

* a scripted predictor on the kinematic world, whose predictions are known exactly, pins
  down the monitor's and the replanner's behaviour;
* a model learned in the kinematic world (real collect + learn stages, small) checks
  ``evaluate``: results.jsonl fields, determinism, plan-only jobs, MLflow logging, model refs.
"""

from __future__ import annotations


import numpy as np
import pytest
from omegaconf import OmegaConf

from affexp import registry
from affexp.errors import DataError
from affexp.execution.executor import Executor
from affexp.execution.looking import LOOK
from affexp.execution.outcomes import SuccessCriteria, judge
from affexp.execution.replanning import make_replanner
from affexp.execution.settings import ExecuteSettings
from affexp.execution.results import ADDED_FIELDS, FIELDS, read_results
from affexp.recording import Recorder
from affexp.simulators.behaviours import expand
from affexp.stages.evaluate import evaluate, format_results_table
from affexp.stages.learn import MODEL_FILE
from affexp.stages.model_ref import load_model_ref
from affexp.tracking import Tracker
from affexp.types import ACTIONS, Plan, PlanStep, Scene, SceneObject

from execute_support import CENTRED_BOX, CLEAR, KINEMATIC, compose_cfg, scenario_file

# ----------------------------------------------------------- scripted predictor
class TranslationCounter:
    """Predicts effect id = the encoder's translation in decimetres (rounded), whatever the
    action, and a 0.4 m translation for move-forward.

    A plan made on a clear floor predicts ids 0, 4, 8 for three forward moves; if a box
    stops the robot, the id predicted for the next move no longer matches.
    """

    actions = ACTIONS

    def __init__(self, layout):
        self.layout = layout
        self.t = layout.index("encoder.translation")

    def predict_action(self, action, entities):
        e = np.atleast_2d(entities)
        ids = np.floor(e[:, self.t] / 0.1 + 0.5).astype(int)
        eff = np.zeros_like(e, dtype=np.float64)
        if action == "move-forward":
            eff[:, self.t] = 0.4
        return ids, eff


class CompactTranslationCounter(TranslationCounter):
    """The same, saying what it reads and writes: the search then carries compact states
    (affexp/planning/states.py), as it does for every learned model."""

    def reads(self, action):
        return np.array([self.t])

    writes = reads


def forward_plan(model, entity, n: int) -> Plan:
    steps, e = [], np.asarray(entity, dtype=np.float64)
    for _ in range(n):
        ids, eff = model.predict_action("move-forward", e)
        steps.append(PlanStep("move-forward", int(ids[0]), e + eff[0], eff[0]))
        e = e + eff[0]
    return Plan(True, tuple(steps))


@pytest.fixture()
def scripted():
    sim = registry.build("simulator", {"name": "kinematic", "scanner": {"rows": 60, "cols": 60, "noise_sigma": 0.0}})
    ext = registry.build("features", {"name": "range_grid", "grid": [30, 30]})
    sim.reset(Scene())
    ext.fit([sim.observe()])
    return sim, ext, TranslationCounter(ext.layout_)


def _start(sim, ext, scene):
    gt = sim.reset(scene, seed=0)
    return gt, ext.transform([sim.observe()])[0]


def test_monitor_next_flags_the_step_after_a_blocked_move(scripted):
    sim, ext, model = scripted
    gt, e0 = _start(sim, ext, Scene())
    plan = forward_plan(model, e0, 3)
    assert plan.effect_ids == [0, 4, 8]
    # the world changed after planning: a heavy box's near face is now 0.8 m ahead
    box = SceneObject("box", (0.2, 0.2, 0.2), (0.90, 0.0), mass=6.0)
    gt, _ = _start(sim, ext, Scene((box,)))
    result = Executor(sim, ext, model, "next").run(plan, e0, gt)
    assert result.execution.actions == ("move-forward",) * 3
    assert result.monitor == ["ok", "failed", "ok"]  # after step 1 the translation is 0.575, not 0.8 m
    (d,) = result.detections
    assert (d.after_step, d.action, d.planned, d.observed) == (1, "move-forward", 8, 6)
    crit = SuccessCriteria.from_config({"min_forward_displacement": 1.0}, "advance")
    assert not judge(crit, result.execution).success


def test_monitor_all_also_checks_the_final_state(scripted):
    sim, ext, model = scripted
    gt, e0 = _start(sim, ext, Scene())
    plan = forward_plan(model, e0, 2)
    box = SceneObject("box", (0.2, 0.2, 0.2), (0.95, 0.0), mass=6.0)
    gt, _ = _start(sim, ext, Scene((box,)))
    nxt = Executor(sim, ext, model, "next").run(plan, e0, gt)
    assert nxt.monitor == ["ok", "ok"]  # "next" has nothing to compare after the last step
    gt, _ = _start(sim, ext, Scene((box,)))
    every = Executor(sim, ext, model, "all").run(plan, e0, gt)
    assert every.monitor == ["ok", "failed"]
    assert {d.action for d in every.detections} == set(ACTIONS)  # the scripted ids ignore the action


ADVANCE_1M2 = {"name": "advance", "effect": [{"feature": "encoder.translation", "target": 1.2, "tolerance": 0.08}]}


def test_goal_monitor_flags_a_blocked_move_and_stays_quiet_on_a_free_run(scripted):
    from affexp.planning.goals import Goal

    sim, ext, model = scripted
    goal = Goal.from_config(ADVANCE_1M2, model.layout)
    gt, e0 = _start(sim, ext, Scene())
    plan = forward_plan(model, e0, 3)
    free = Executor(sim, ext, model, "goal").run(plan, e0, gt, goal=goal)
    assert free.monitor == ["ok", "ok", "ok"] and not free.detections
    box = SceneObject("box", (0.2, 0.2, 0.2), (0.90, 0.0), mass=6.0)
    gt, _ = _start(sim, ext, Scene((box,)))
    blocked = Executor(sim, ext, model, "goal").run(plan, e0, gt, goal=goal)
    # after the 2nd move the translation is 0.575 m, not 0.8: off by more than the 8 cm
    # tolerance, and one more predicted 0.4 m cannot make 1.2 m any more
    assert blocked.monitor == ["ok", "failed", "failed"]
    assert blocked.detections[0].after_step == 1 and blocked.detections[0].action == "move-forward"
    assert blocked.detections[-1].action == "(end)"


def test_goal_monitor_slack_forgives_a_near_miss_at_every_step_but_never_a_wrong_effect_id(scripted):
    from affexp.planning.goals import Goal

    sim, ext, model = scripted
    goal = Goal.from_config(ADVANCE_1M2, model.layout)  # within 1.12-1.28 m, scale 0.08 m
    gt, e0 = _start(sim, ext, Scene())
    plan = forward_plan(model, e0, 3)

    def run(box_x, slack, goal=goal):
        # a heavy box whose near face stops the robot after box_x - 0.325 m of travel
        box = SceneObject("box", (0.2, 0.2, 0.2), (box_x, 0.0), mass=6.0)
        gt, _ = _start(sim, ext, Scene((box,)))
        return Executor(sim, ext, model, "goal", monitor_slack=slack).run(plan, e0, gt, goal=goal)

    # the box stops the last move at 1.10 m: 2 cm (0.25 scales) short of the goal
    assert run(1.425, 0.0).monitor == ["ok", "ok", "failed"]
    assert run(1.425, 0.3).monitor == ["ok", "ok", "ok"]
    # stopped at 0.975 m the miss is 1.8 scales: a slack of 0.9 does not cover it, one of 2 does
    assert run(1.30, 0.9).monitor == ["ok", "ok", "failed"]
    assert run(1.30, 2.0).monitor == ["ok", "ok", "ok"]
    # before the last step the slack holds for the predicted end: the second move stops at
    # 0.70 m (10 cm off the plan), one more predicted 0.4 m ends 0.25 scales short - no
    # failure with 0.3 of slack; the box then blocks the last move, which the end test sees
    assert run(1.025, 0.0).monitor == ["ok", "failed", "failed"]
    assert run(1.025, 0.3).monitor == ["ok", "ok", "failed"]
    # a slack per goal applies to its own goal only (goals it does not name get none)
    assert run(1.425, {goal.name: 0.3}).monitor == ["ok", "ok", "ok"]
    assert run(1.425, {"stack": 0.3}).monitor == ["ok", "ok", "failed"]
    # an effect id the goal asks for must match whatever the slack: the scripted id is the
    # translation in decimetres, 11 where the box stopped the robot, 12 on a free run
    with_id = Goal.from_config({**ADVANCE_1M2, "effect_id": {"action": "move-forward", "id": 12}}, model.layout)
    assert run(1.425, 5.0, with_id).monitor == ["ok", "ok", "failed"]
    assert run(2.5, 5.0, with_id).monitor == ["ok", "ok", "ok"]


def test_goal_monitor_ignores_what_the_goal_does_not_measure(scripted):
    from affexp.planning.goals import Goal

    sim, ext, model = scripted
    goal = Goal.from_config(ADVANCE_1M2, model.layout)
    gt, e0 = _start(sim, ext, Scene())
    plan = forward_plan(model, e0, 3)
    # a ball far to the side appears in the scan but changes no encoder: the id monitor's
    # scripted ids follow the translation only, the goal monitor looks at it alone
    ball = SceneObject("sphere", (0.15,), (1.0, 1.0), mass=1.0)
    gt, _ = _start(sim, ext, Scene((ball,)))
    result = Executor(sim, ext, model, "goal").run(plan, e0, gt, goal=goal)
    assert result.monitor == ["ok", "ok", "ok"]


@pytest.mark.parametrize("compact", [False, True])
def test_replanning_from_the_perceived_entity_keeps_the_achieved_effect(scripted, compact):
    sim, ext, model = scripted
    if compact:
        model = CompactTranslationCounter(model.layout)
    goal = {"name": "advance", "effect": [{"feature": "encoder.translation", "target": 1.2, "tolerance": 0.15}]}
    gt, e0 = _start(sim, ext, Scene())
    plan = forward_plan(model, e0, 3)
    box = SceneObject("box", (0.2, 0.2, 0.2), (1.025, 0.0), mass=6.0)  # the 2nd move is stopped after 0.3 m
    gt, _ = _start(sim, ext, Scene((box,)))
    calls = []
    inner = make_replanner(model, goal, {"name": "bfs", "max_depth": 4})

    def replanner(entity, achieved):
        calls.append(float(achieved[model.t]))
        return inner(entity, achieved)

    result = Executor(sim, ext, model, "next", max_replans=1).run(plan, e0, gt, replanner=replanner)
    # detection after the 2nd move (0.4 + 0.3 m): the replan knows 0.7 m are done, so one
    # more predicted 0.4 m move reaches 1.2 +- 0.15 m (planning from zero would need three)
    assert calls == [pytest.approx(0.7, abs=0.01)]
    assert result.replans == 1
    assert result.plans[1].actions == ["move-forward"]
    assert [s.plan_index for s in result.steps] == [0, 0, 1]


@pytest.mark.parametrize("budget, replans", [(0, 0), (2, 1)])
def test_without_a_new_plan_the_robot_goes_on_with_the_old_one(scripted, budget, replans):
    sim, ext, model = scripted
    gt, e0 = _start(sim, ext, Scene())
    plan = forward_plan(model, e0, 3)
    gt, _ = _start(sim, ext, Scene((SceneObject("box", (0.2, 0.2, 0.2), (0.90, 0.0), mass=6.0),)))
    unreachable = make_replanner(model, {"name": "far", "effect": [{"feature": "encoder.translation", "target": 5.0}]},
                                 {"name": "bfs", "max_depth": 2})
    result = Executor(sim, ext, model, "next", max_replans=budget).run(plan, e0, gt, replanner=unreachable)
    assert result.replans == replans and not any(p.found for p in result.plans[1:])
    assert result.execution.actions == tuple(plan.actions) and result.detections
    assert [s.step for s in result.steps] == [0, 1, 2] and result.stopped == ""


# ------------------------------------------------------ learned kinematic model
def with_scenarios(path_or_name: str, *extra: str):
    return compose_cfg([*KINEMATIC, f"execute.scenarios={path_or_name}", *extra])


def test_evaluate_sample_plans_writes_every_field_and_logs(kinematic, tmp_path):
    cfg, model = kinematic
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracker = Tracker.start(uri, "test-execute")
    rec = Recorder.to_file(tmp_path / "recording.rrd")
    out = evaluate(cfg, model, tmp_path / "job", tracker=tracker, recorder=rec, execute=True)
    rec.flush()
    tracker.end()
    results = read_results(out["results_file"])
    n_sample = 13  # the thesis scenes of figures 7.2 and 7.3 plus the two-box stack
    assert results == out["results"] and len(results) == n_sample
    for r in results:
        assert set(FIELDS) <= set(r) and set(ADDED_FIELDS) <= set(r)
        assert r["plan_status"] == ("found" if r["plan_found"] else "no_plan")
        looks = r["looks"]   # method=affexp looks around when the first search finds nothing
        if looks is not None:
            made = looks["actions"]
            wanted = ExecuteSettings.from_config(cfg.execute).looks_for(r["goal"])
            assert made == list(wanted)[:len(made)] and looks["found"] == r["plan_found"]
            assert r["plan"][:len(made)] == (made if r["plan_found"] else [])
        if r["plan_found"]:
            assert r["plan_message"].startswith("plan of")
        elif looks is None or not r["plan_message"].endswith("turned down (execute.look_max_actions, look_skip_undo)"):
            # every plan up to max_depth tried, or the plan check's budget spent (plans turned
            # down by planner.min_last_change count against it)
            assert r["plan_message"].startswith((f"no plan within depth {cfg.planner.max_depth}",
                                                 "no plan: the first 24 plans"))
        assert r["goal"] in ("advance", "approach", "lift", "stack")
        assert len(r["predicted"]) == len(r["plan"])
        assert r["executed"] == r["plan_found"]
        assert len(r["monitor"]) == len(r["executed_actions"]) == len(r["trajectory"]) - 1
        looked = len(looks["actions"]) if looks is not None and r["executed"] else 0
        assert r["monitor"][:looked] == [LOOK] * looked and set(r["monitor"][looked:]) <= {"ok", "failed"}
        assert (r["success"] is None) == (not r["executed"])
        fs = r["final_state"]
        assert {"x", "y", "yaw"} == set(fs["robot"]) and {"held", "touched", "objects"} <= set(fs)
        n_objects = len(r["scene"]["objects"]) + (r["scene"]["crane_load"] is not None)
        assert len(fs["objects"]) == n_objects
        assert all({"shape", "size", "position", "yaw"} <= set(o) for o in fs["objects"])
        assert r["timings"]["total_s"] >= r["timings"]["plan_s"] >= 0
    assert out["execute/all/scenarios"] == n_sample
    assert 0.0 <= out["execute/all/plan_found_rate"] <= 1.0
    table = format_results_table(results)
    assert "advance/clear" in table and "stack/box-left" in table
    assert (tmp_path / "job" / "figures" / "execute_scenarios.png").stat().st_size > 10_000
    assert (tmp_path / "recording.rrd").stat().st_size > 10_000

    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    run = client.get_run(tracker.run_id)
    assert "execute/advance/plan_found_rate" in run.data.metrics
    logged = {a.path for a in client.list_artifacts(tracker.run_id, "execute")}
    assert {"execute/results_table.json", "execute/scenarios.png", "execute/results.jsonl"} <= logged


def test_clear_advance_succeeds_in_the_kinematic_world(kinematic, tmp_path):
    cfg, model = kinematic
    c = with_scenarios(scenario_file(tmp_path, [{"name": "clear", "goal": "advance", "scene": CLEAR}]))
    (r,) = evaluate(c, model, tmp_path, execute=True)["results"]
    assert expand(r["plan"]) == ["move-forward"] * 3   # perhaps through move-forward+move-forward
    assert r["success"] is True and r["outcome"]["measures"]["forward"] == pytest.approx(1.2, abs=0.01)


def test_same_config_and_seed_give_the_same_results(kinematic, tmp_path):
    cfg, model = kinematic
    f = scenario_file(tmp_path, [{"name": "clear", "scene": CLEAR},
                                 {"name": "box", "goal": "lift", "scene": CENTRED_BOX}])
    c = with_scenarios(f, "execute.monitor=all")
    a = evaluate(c, model, tmp_path / "a", execute=True)["results"]
    b = evaluate(c, model, tmp_path / "b", execute=True)["results"]
    strip = [{k: v for k, v in r.items() if k != "timings"} for r in a]
    assert strip == [{k: v for k, v in r.items() if k != "timings"} for r in b]
    assert a[0]["goal"] == "advance"  # no goal in the scenario: cfg.goal


def test_plan_only_has_plan_fields_and_null_success(kinematic, tmp_path):
    cfg, model = kinematic
    c = with_scenarios(scenario_file(tmp_path, [{"name": "clear", "goal": "advance", "scene": CLEAR}]))
    out = evaluate(c, model, tmp_path, execute=False)
    (r,) = out["results"]
    assert r["plan_found"] and r["plan"] and not r["executed"] and r["success"] is None and r["monitor"] == []
    assert "plan/advance/plan_found_rate" in out and not any(k.startswith("execute/") for k in out)


def test_robustness_grid_map(kinematic, tmp_path):
    cfg, model = kinematic
    c = compose_cfg([*KINEMATIC, "experiment=robustness_grid", "planner.max_depth=3",
                     "execute.generators.robustness_grid.x=[0.4,0.6]", "execute.generators.robustness_grid.y=[-0.1,0.1]"])
    assert c.execute.scenarios == "robustness_grid" and c.goal.name == "advance"
    out = evaluate(c, model, tmp_path, execute=True)
    assert len(out["results"]) == 9
    assert {(r["meta"]["row"], r["meta"]["col"]) for r in out["results"]} == {(i, j) for i in range(3) for j in range(3)}
    assert (tmp_path / "figures" / "execute_robustness_grid.png").stat().st_size > 10_000


def test_load_model_ref_from_file_folder_and_mlflow_run(kinematic, tmp_path):
    cfg, model = kinematic
    path = model.save(tmp_path / "m" / MODEL_FILE)
    assert load_model_ref(str(path), cfg).hash == model.hash
    assert load_model_ref(str(path.parent), cfg).hash == model.hash
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracker = Tracker.start(uri, "test-model-ref")
    tracker.log_artifact(path, "model")
    tracker.end()
    run_cfg = OmegaConf.merge(cfg, {"tracking": {"uri": uri}})
    assert load_model_ref(tracker.run_id, run_cfg).hash == model.hash
    assert load_model_ref(f"runs:/{tracker.run_id}/model", run_cfg).hash == model.hash
    with pytest.raises(DataError, match="not found in"):
        load_model_ref("0" * 32, run_cfg)
    with pytest.raises(DataError, match="neither a model file"):
        load_model_ref(str(tmp_path / "nothing-here"), run_cfg)


def test_evaluate_on_the_scene_benchmark_logs_its_metrics(kinematic, tmp_path):
    cfg, model = kinematic
    c = compose_cfg([*KINEMATIC, "execute.scenarios=benchmark", f"cache_dir={tmp_path / 'cache'}",
                     "execute.generators.benchmark.goals=[lift]", "execute.generators.benchmark.positives=2",
                     "execute.generators.benchmark.negatives=1"])
    out = evaluate(c, model, tmp_path / "job", execute=True)
    assert [r["meta"]["benchmark"]["kind"] for r in out["results"]] == ["positive", "positive", "negative"]
    # a positive's box is one to three actions from the magnet, ahead of the scanner or beside it
    in_view = out["execute/benchmark/lift/positives_in_view"]
    assert in_view in (0.0, 1.0, 2.0) and out["execute/benchmark/lift/positives"] == 2.0
    assert 0.0 <= out["execute/benchmark/lift/success"] <= 1.0
    # every name the README's metrics table gives for the benchmark is logged
    from readme_metrics import missing_metrics, readme_metrics

    names = readme_metrics("execute, on the scene benchmark")
    assert len(names) == 19 and not missing_metrics(names, set(out))
