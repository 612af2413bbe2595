"""Sequence instances, equivalence report and macros on the kinematic world, end to end.

One tiny model (debug=kinematic) is learned once for the module; the scenarios are a 2 x 3
robustness grid and plans have at most 3 actions, so everything runs in seconds.
"""

from __future__ import annotations

import numpy as np
import pytest
from hydra import compose, initialize_config_module
from mlflow.tracking import MlflowClient
from readme_metrics import missing_metrics, readme_metrics

from affexp import registry
from affexp.data.dataset import Dataset
from affexp.execution.scenarios import load_scenarios
from affexp.recording import Recorder
from affexp.sequences.instances import write_sequence_dataset
from affexp.sequences.macros import MacroSet
from affexp.sequences.naming import behaviour_name
from affexp.execution.executor import Executor
from affexp.execution.goal_files import GoalConfigs
from affexp.sequences.runs import instance_from_execution, replay_results, run_sequence
from affexp.sequences.stage import run_sequences
from affexp.stages.collect import collect
from affexp.stages.evaluate import evaluate
from affexp.stages.learn import learn
from affexp.stages.plan import plan as plan_stage
from affexp.tracking import Tracker

OVERRIDES = [
    "experiment=macros", "debug=kinematic", "planner.max_depth=3",
    "execute.generators.robustness_grid.x=[0.4,0.8]", "execute.generators.robustness_grid.y=[-0.4,0.4]",
    "execute.generators.robustness_grid.spacing=0.4",
    "sequences.macros.min_instances=3", "sequences.alternatives=2",
]


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    root = tmp_path_factory.mktemp("macros")
    with initialize_config_module("affexp.conf", version_base="1.3"):
        cfg = compose("config", overrides=OVERRIDES)
    off = Tracker.disabled()
    dataset = collect(cfg.collect, cfg.simulator, cfg.features, cfg.seed, root / "collect", tracker=off,
                      recorder=Recorder.disabled(), progress=False)
    model = learn(dataset, cfg.learn, cfg.clusterer, cfg.classifier, cfg.seed, root / "learn", tracker=off,
                  effect_predictor_cfg=cfg.effect_predictor)
    return cfg, model, root


def test_every_executed_plan_becomes_a_sequence_instance(learned, tmp_path):
    cfg, model, _ = learned
    rows = evaluate(cfg, model, tmp_path / "eval", execute=True)["results"]
    executed = [r for r in rows if r["executed"] and r["executed_actions"]]
    assert executed, "the tiny model should find some plans on the grid"
    sim, extractor = registry.build("simulator", cfg.simulator), registry.build("features", cfg.features)
    try:
        instances = replay_results(rows, sim, extractor)  # checks each replay ends where the execution did
    finally:
        sim.close()
    ds = write_sequence_dataset(tmp_path / "seq", instances, model.layout)
    assert len(ds) == len(executed)
    assert list(ds.actions) == [behaviour_name(r["executed_actions"]) for r in executed]
    assert [o["scenario"] for o in ds.outcomes] == [r["name"] for r in executed]
    assert [o["success"] for o in ds.outcomes] == [r["success"] for r in executed]
    t = model.layout.index("encoder.translation")
    for i, r in enumerate(executed):  # the total effect is the robot's own odometry over the sequence
        before, after = ds.raw(i)
        assert ds.effects[i, t] == pytest.approx(after.translation - before.translation, abs=1e-5)
        assert ds.scenes[i].to_dict() == r["scene"]


def test_an_executor_record_gives_the_instance_a_replay_gives(learned):
    cfg, model, _ = learned
    goal_cfg = GoalConfigs(cfg.goal).get(None)
    sim, extractor = registry.build("simulator", cfg.simulator), registry.build("features", cfg.features)
    try:
        for scenario in load_scenarios("robustness_grid", cfg.execute.generators):
            start = sim.reset(scenario.scene, seed=5)
            obs = sim.observe()
            entity = extractor.fit([obs]).transform([obs])[0]
            plan = plan_stage(model, entity, goal_cfg, cfg.planner)
            if plan.found:
                break
        assert plan.found
        result = Executor(sim, extractor, model).run(plan, entity, start)
        inst = instance_from_execution(scenario=scenario.name, goal="advance", scene=scenario.scene, seed=5,
                                       entity=entity, result=result, success=None)
        run = run_sequence(sim, extractor, scenario.scene, 5, plan.actions)
    finally:
        sim.close()
    assert inst.behaviour == behaviour_name(plan.actions) == behaviour_name(run.actions)
    np.testing.assert_array_equal(inst.entity, run.entity)
    np.testing.assert_array_equal(inst.entity_after, run.entity_after)
    assert inst.final_state == run.final_state


def test_the_sequences_stage_reports_and_learns_macros(learned, tmp_path):
    cfg, model, _ = learned
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracker = Tracker.start(uri, "macros-test")
    out = run_sequences(cfg, model, tmp_path / "job", tracker=tracker)
    tracker.end()

    seq = Dataset.load(out["sequences_dir"])
    assert out["sequences/trials"] == len({(o["goal"], o["scenario"], a) for o, a in zip(seq.outcomes, seq.actions)})
    assert set(seq.actions) >= {m[len("macro:"):] for m in out["macros"]}
    macros = MacroSet.load(out["macros_file"])
    assert macros.names == tuple(out["macros"]) and len(macros) >= 1

    rows = out["comparison"]
    scenarios = load_scenarios("robustness_grid", cfg.execute.generators)
    assert len(scenarios) == 6
    assert [r["scenario"] for r in rows] == [s.name for s in scenarios for _ in ("atomic", "macros")]
    for r in rows:
        if r["variant"] == "macros" and r["uses_macro"]:
            assert r["actions"] > r["depth"]  # a macro step runs several atomic actions
    assert out["sequences/compare/atomic/scenarios"] == 6

    client = MlflowClient(uri)
    files = {a.path for a in client.list_artifacts(tracker.run_id, "sequences")}
    assert {"sequences/equivalence_classes.json", "sequences/equivalence_trials.json", "sequences/equivalence.png",
            "sequences/compare.json", "sequences/compare.png", "sequences/macros.affexp"} <= files
    metrics = client.get_run(tracker.run_id).data.metrics
    assert "sequences/classes/entity" in metrics and "sequences/compare/nodes_expanded_ratio" in metrics
    assert not missing_metrics(readme_metrics("sequences (`experiment=macros`)"), set(metrics))


def test_the_stage_is_deterministic(learned, tmp_path):
    cfg, model, _ = learned
    a = run_sequences(cfg, model, tmp_path / "a")
    b = run_sequences(cfg, model, tmp_path / "b")
    assert Dataset.load(a["sequences_dir"]).hash == Dataset.load(b["sequences_dir"]).hash
    assert MacroSet.load(a["macros_file"]).hash == MacroSet.load(b["macros_file"]).hash
    strip = [{k: v for k, v in r.items() if k != "plan_seconds"} for r in a["comparison"]]
    assert strip == [{k: v for k, v in r.items() if k != "plan_seconds"} for r in b["comparison"]]
    np.testing.assert_array_equal(Dataset.load(a["sequences_dir"]).effects, Dataset.load(b["sequences_dir"]).effects)
