"""Sequence behaviours (``collect.sampler.sequences``): collected, learned and planned with as
one action, executed as their atomic actions - in the kinematic world."""

from __future__ import annotations

import numpy as np
import pytest

from affexp import registry
from affexp.execution.executor import Executor
from affexp.execution.report import atomic_length, plan_code
from affexp.planning.goals import Goal
from affexp.types import ACTIONS, Scene

from execute_support import compose_cfg, learned_model

FF = "move-forward+move-forward"


class Odometer:
    """A scripted predictor: move-forward adds 0.4 m of encoder translation, the sequence
    move-forward+move-forward 0.8 m; every other action changes nothing."""

    actions = (*ACTIONS, FF)

    def __init__(self, layout):
        self.layout = layout
        self.t = layout.index("encoder.translation")

    def predict_action(self, action, entities):
        e = np.atleast_2d(entities)
        eff = np.zeros_like(e, dtype=np.float64)
        eff[:, self.t] = {"move-forward": 0.4, FF: 0.8}.get(action, 0.0)
        return np.zeros(len(e), dtype=np.int64), eff


def test_a_plan_through_a_sequence_is_one_step_shorter_and_runs_all_its_actions():
    sim = registry.build("simulator", {"name": "kinematic", "scanner": {"rows": 30, "cols": 30, "noise_sigma": 0.0}})
    ext = registry.build("features", {"name": "range_grid", "grid": [30, 30]})
    gt = sim.reset(Scene(), seed=0)
    ext.fit([sim.observe()])
    model = Odometer(ext.layout_)
    e0 = ext.transform([sim.observe()])[0]
    goal = Goal.from_config({"name": "advance", "effect": [
        {"feature": "encoder.translation", "target": 1.2, "tolerance": 0.05}]}, model.layout)
    plan = registry.build("planner", {"name": "bfs", "max_depth": 3}).plan(model, e0, goal)
    assert plan.found and len(plan.actions) == 2 and FF in plan.actions      # 0.8 + 0.4 in two steps
    assert atomic_length(plan.actions) == 3 and plan_code(plan.actions) in ("(FF)F", "F(FF)")
    result = Executor(sim, ext, model, "goal").run(plan, e0, gt, goal=goal)
    assert result.execution.actions == tuple(plan.actions) and result.monitor == ["ok", "ok"]
    assert result.steps[-1].ground_truth.robot_pose[0] == pytest.approx(1.2, abs=0.02)   # three real moves


def test_collected_sequences_are_learned_as_actions(tmp_path):
    from affexp.recording import Recorder
    from affexp.stages.collect import collect
    from affexp.tracking import Tracker

    cfg = compose_cfg(["debug=kinematic", "collect.settings=16",
                       f"collect.sampler.sequences=[{FF},turn-left+move-forward]"])
    ds = collect(cfg.collect, cfg.simulator, cfg.features, cfg.seed, tmp_path / "collect",
                 tracker=Tracker.disabled(), recorder=Recorder.disabled(), progress=False)
    # every setting tries the five actions, then the sequences, each from the same start
    assert sorted(set(ds.actions)) == sorted((*ACTIONS, FF, "turn-left+move-forward"))
    t = ds.layout.index("encoder.translation")
    one = ds.effect_columns(ds.indices("move-forward"), [t])[:, 0]
    two = ds.effect_columns(ds.indices(FF), [t])[:, 0]
    free = one > 0.39                                   # nothing stopped the single move ...
    assert free.sum() >= 8 and np.all(two[free] > one[free])             # ... and the sequence drove on,
    assert np.isclose(two[free], 0.8, atol=0.01).mean() >= 0.6           # mostly both moves' worth
    model = learned_model(cfg, tmp_path)               # the same dataset, found in the cache
    # method=affexp mirrors the turns (learn.mirror): the right turn's sequence, never tried,
    # is learned from the left one's 16 instances seen in the mirror
    assert model.actions == (*ACTIONS, FF, "turn-left+move-forward", "turn-right+move-forward")
    assert model.report["actions"][FF]["instances"] == 16
    assert model.report["actions"]["turn-right+move-forward"]["instances"] == 16
    assert model.report["actions"]["turn-left+move-forward"]["instances"] == 16   # no right one to mirror into it
