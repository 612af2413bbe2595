"""The scene benchmark in the DART world: every family yields scenes whose witness works."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf

from affexp import registry
from affexp.benchmark.generate import generate_benchmark
from affexp.execution.goal_files import GoalConfigs
from affexp.execution.outcomes import Execution, SuccessCriteria, judge
from affexp.simulators.spec import RobotSpec
from affexp.types import Scene

EXECUTE = Path(__file__).resolve().parents[3] / "conf" / "execute" / "default.yaml"
SIM = {"name": "dart", "scanner": {"rows": 90, "cols": 90}}


def test_benchmark_witnesses_reach_their_goals_in_dart() -> None:
    params = dict(OmegaConf.to_container(OmegaConf.load(EXECUTE))["generators"]["benchmark"])
    params.update(positives=2, negatives=1)
    scenarios, stats = generate_benchmark(params, SIM, {"name": "range_grid"})
    assert {s["goal"] for s in scenarios} == {"advance", "approach", "lift", "stack"}
    assert all(stats[g]["positive"]["kept"] == 2 for g in stats)
    sim = registry.build("simulator", SIM)
    goals = GoalConfigs()
    try:
        for s in scenarios:
            if s["meta"]["benchmark"]["kind"] != "positive":
                continue
            witness = tuple(s["meta"]["benchmark"]["witness"])
            start = sim.reset(Scene.from_dict(s["scene"]), seed=11)    # another noise seed: the truth is physics
            after = tuple(sim.act(a) for a in witness)
            criteria = SuccessCriteria.from_config(goals.get(s["goal"])["success"], s["goal"])
            assert judge(criteria, Execution(start, witness, after), RobotSpec()).success, s["name"]
    finally:
        sim.close()
