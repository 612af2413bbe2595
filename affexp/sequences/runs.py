"""Running one action sequence from a scene and turning the run into a sequence instance.

The simulators are deterministic (the same scene and seed give bit-identical observations,
see :class:`~affexp.protocols.Simulator`), and the execute stage perceives once after the
reset and once after every action. :func:`run_sequence` makes the very same calls, so it
reproduces an execution recorded in ``results.jsonl`` exactly - the entity the robot
planned from, the entity after the last action and the raw scans around them - without
the executor having to keep them. It also runs sequences nobody executed yet (the other
plans of a scene, for behaviour equivalence).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from affexp.errors import DataError
from affexp.execution.outcomes import Execution, SuccessCriteria, judge
from affexp.execution.results import final_state
from affexp.protocols import FeatureExtractor, Simulator
from affexp.sequences.instances import SequenceInstance
from affexp.simulators.behaviours import perform
from affexp.simulators.spec import RobotSpec
from affexp.types import GroundTruth, Observation, Scene

#: Robot pose agreement (metres, radians) asked of a replay against the recorded final state.
REPLAY_TOLERANCE = 1e-6


@dataclass(frozen=True)
class SequenceRun:
    """What one run of ``actions`` from a scene perceived and what really happened."""

    actions: tuple[str, ...]
    entity: np.ndarray
    entity_after: np.ndarray
    before: Observation
    after: Observation
    execution: Execution

    @property
    def final_state(self) -> dict[str, Any]:
        return final_state(self.execution.final, any(g.touched for g in self.execution.after))


def run_sequence(sim: Simulator, extractor: FeatureExtractor, scene: Scene, seed: int,
                 actions: Sequence[str]) -> SequenceRun:
    """Reset to ``scene`` with ``seed``, perceive, run ``actions`` perceiving after each (as
    the executor does); stops early, like the executor, when the physics goes unstable."""
    start = sim.reset(scene, seed=seed)
    obs = sim.observe()
    extractor.fit([obs])
    entity = np.asarray(extractor.transform([obs])[0])
    before, after = obs, obs
    done: list[str] = []
    truths: list[GroundTruth] = []
    for a in actions:
        gt = perform(sim, a)
        done.append(a)
        truths.append(gt)
        if gt.unstable:
            break
        after = sim.observe()
    entity_after = entity if after is before else np.asarray(extractor.transform([after])[0])
    return SequenceRun(tuple(done), entity, entity_after, before, after, Execution(start, tuple(done), tuple(truths)))


def judged(run: SequenceRun, criteria: SuccessCriteria | None, robot: RobotSpec | None = None) -> bool | None:
    """The ground-truth verdict on a run (None when the goal has no ``success:`` criteria)."""
    return None if criteria is None else judge(criteria, run.execution, robot).success


def as_instance(run: SequenceRun, *, scenario: str, goal: str, scene: Scene, seed: int, success: bool | None,
                info: Mapping[str, Any] | None = None) -> SequenceInstance:
    """The run as a relation instance of the behaviour ``run.actions``."""
    return SequenceInstance(scenario=scenario, goal=goal, scene=scene, actions=run.actions, entity=run.entity,
                            entity_after=run.entity_after, before=run.before, after=run.after, success=success,
                            final_state=run.final_state, seed=seed, info=dict(info or {}))


def replay_results(rows: Iterable[Mapping[str, Any]], sim: Simulator,
                   extractor: FeatureExtractor) -> list[SequenceInstance]:
    """One sequence instance per executed row of a ``results.jsonl`` (see the module doc).

    The replay's final robot pose must match the recorded one; a mismatch means the results
    were made with another simulator or config and is a :class:`DataError`. The replay is
    bit-exact for executions without replanning (the execute stage's default); a replanned
    execution restarts without a fresh observation, so its sensor noise differs slightly.
    """
    out = []
    for row in rows:
        actions = list(row.get("executed_actions") or [])
        if not row.get("executed") or not actions:
            continue
        scene = Scene.from_dict(row["scene"])
        run = run_sequence(sim, extractor, scene, int(row["seed"]), actions)
        _check_replay(row, run)
        out.append(as_instance(run, scenario=str(row["name"]), goal=str(row["goal"]), scene=scene,
                               seed=int(row["seed"]), success=row.get("success"),
                               info={"source": "results", "plan": list(row.get("plan") or []),
                                     "replans": int(row.get("replans") or 0)}))
    return out


def _check_replay(row: Mapping[str, Any], run: SequenceRun) -> None:
    want = (row.get("final_state") or {}).get("robot")
    if not want:
        return
    got = run.final_state["robot"]
    if any(abs(float(got[k]) - float(want[k])) > REPLAY_TOLERANCE for k in ("x", "y", "yaw")):
        raise DataError(f"replaying scenario {row['name']!r} ends at {got}, results.jsonl recorded {want}; "
                        f"replay with the simulator and config that produced the results")


def instance_from_execution(*, scenario: str, goal: str, scene: Scene, seed: int, entity: np.ndarray,
                            result: Any, success: bool | None) -> SequenceInstance | None:
    """The sequence instance of one :class:`~affexp.execution.executor.ExecutionResult`
    (``entity`` is the one planned from), for a caller that holds the executor's records
    instead of a results file; None when nothing was executed. The executor keeps no raw
    scans, so such instances carry features only (:func:`replay_results` has both)."""
    ex = result.execution
    if not ex.actions:
        return None
    return SequenceInstance(scenario=scenario, goal=goal, scene=scene, actions=tuple(ex.actions),
                            entity=np.asarray(entity), entity_after=np.asarray(result.final_entity), success=success,
                            final_state=final_state(ex.final, any(g.touched for g in ex.after)), seed=seed,
                            info={"source": "executor", "replans": int(result.replans)})
