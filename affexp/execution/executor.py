"""Running a plan in the simulator, with monitoring and (optionally) replanning.

The plan's actions run one by one from the scene it was planned in; after each one the
robot perceives again and the :class:`~affexp.execution.monitor.Monitor` compares
predictions. Without replanning (the thesis' setting) a detection is recorded and the
plan runs on to its end, so that the ground truth can say whether the detected deviation
really spoiled the outcome. With replanning, a detection stops the plan and the
``replanner`` plans again from what is perceived now, up to ``max_replans`` times. A new
plan replaces the old one; when no plan is found, the robot goes on with the plan in
hand (replanning never leaves it with less than it had); once the budget is spent the
last plan runs to its end as without replanning.
Physics instability stops the execution at once (it is never a normal outcome).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from affexp.execution.monitor import Detection, Monitor
from affexp.execution.outcomes import Execution
from affexp.execution.recording import ExecutionRecorder
from affexp.protocols import FeatureExtractor, Predictor, Simulator
from affexp.simulators.behaviours import perform
from affexp.types import GroundTruth, Plan

#: ``replanner(entity, achieved_effect) -> Plan``: plan from the perceived entity, knowing
#: the effect (``entity - start entity``) already achieved towards an effect goal.
Replanner = Callable[[np.ndarray, np.ndarray], Plan]


@dataclass(frozen=True)
class StepRecord:
    """One executed action: which plan and step it was, the monitor's verdict, the truth after it."""

    plan_index: int
    step: int
    action: str
    planned_effect_id: int
    status: str
    ground_truth: GroundTruth
    seconds: float


@dataclass
class ExecutionResult:
    """Everything an execution produced; ``plans[0]`` is the original plan."""

    plans: list[Plan]
    steps: list[StepRecord]
    detections: list[Detection]
    start: GroundTruth
    final_entity: np.ndarray
    stopped: str = ""
    seconds: float = 0.0
    replan_seconds: list[float] = field(default_factory=list)

    @property
    def replans(self) -> int:
        return len(self.plans) - 1

    @property
    def execution(self) -> Execution:
        return Execution(self.start, tuple(s.action for s in self.steps), tuple(s.ground_truth for s in self.steps))

    @property
    def monitor(self) -> list[str]:
        return [s.status for s in self.steps]


@dataclass
class Executor:
    """Executes plans on one simulator with one extractor and model (reused across scenarios)."""

    simulator: Simulator
    extractor: FeatureExtractor
    model: Predictor
    monitor_mode: str = "next"
    max_replans: int = 0
    recorder: ExecutionRecorder | None = None
    #: ``Monitor``'s ``slack``: one for every goal, or per goal name (goals not named: 0).
    monitor_slack: float | Mapping[str, float] = 0.0

    def _slack(self, goal: Any) -> float:
        if isinstance(self.monitor_slack, Mapping):
            return float(self.monitor_slack.get(getattr(goal, "name", ""), 0.0))
        return float(self.monitor_slack)

    def perceive(self) -> np.ndarray:
        return np.asarray(self.extractor.transform([self.simulator.observe()])[0])

    def run(self, plan: Plan, start_entity: np.ndarray, start: GroundTruth, *, scenario: int = 0,
            replanner: Replanner | None = None, goal: Any = None,
            done: Sequence[StepRecord] = ()) -> ExecutionResult:
        """Execute ``plan`` from the current simulator state (the one ``start_entity`` was perceived in).

        ``goal`` is the plan's goal (needed by the ``goal`` monitor; effects count from
        ``start_entity``). ``done``: steps already performed since ``start`` (looks), which
        the execution, and so its judgement, begins with."""
        t0 = time.perf_counter()
        start_entity = np.asarray(start_entity)
        result = ExecutionResult(plans=[plan], steps=list(done), detections=[], start=start,
                                 final_entity=start_entity)
        entity, current, index, first = start_entity, plan, 0, 0
        while True:
            may_replan = replanner is not None and result.replans < self.max_replans
            entity, stop_at = self._run_plan(current, index, entity, result, scenario, may_replan, first,
                                             goal=goal, origin=start_entity)
            if result.stopped or stop_at is None or replanner is None:
                break
            t1 = time.perf_counter()
            new = replanner(entity, entity - start_entity)
            result.replan_seconds.append(time.perf_counter() - t1)
            result.plans.append(new)
            if new.found and new.steps:
                current, index, first = new, len(result.plans) - 1, 0
            elif new.found:  # the goal already holds for what is perceived now
                break
            else:  # nothing better from here: go on with the plan in hand
                first = stop_at + 1
                if first >= len(current.steps):
                    break
        result.final_entity = entity
        result.seconds = time.perf_counter() - t0
        return result

    def _run_plan(self, plan: Plan, index: int, entity: np.ndarray, result: ExecutionResult, scenario: int,
                  stop_on_detection: bool, first: int = 0, goal: Any = None,
                  origin: np.ndarray | None = None) -> tuple[np.ndarray, int | None]:
        """Run ``plan`` from step ``first``; returns the last perceived entity and the step
        after which it stopped on a detection (None: it ran to its end or was stopped by
        physics; it stops on detections only with ``stop_on_detection``)."""
        monitor = Monitor(self.model, plan, entity, self.monitor_mode, plan_index=index, goal=goal, origin=origin,
                          slack=self._slack(goal))
        for k in range(first, len(plan.steps)):
            step = plan.steps[k]
            t = time.perf_counter()
            gt = perform(self.simulator, step.action)
            if gt.unstable:
                result.steps.append(StepRecord(index, k, step.action, int(step.effect_id), "failed", gt,
                                               time.perf_counter() - t))
                result.stopped = f"physics unstable: {gt.unstable_reason or 'unknown reason'}"
                return entity, None
            new = self.perceive()
            found = monitor.check(k, new)
            status = "failed" if found else "ok"
            result.steps.append(StepRecord(index, k, step.action, int(step.effect_id), status, gt,
                                           time.perf_counter() - t))
            result.detections.extend(found)
            if self.recorder is not None:
                self.recorder.log_step(scenario, index, k, step.action, int(step.effect_id),
                                       np.asarray(step.predicted_effect), new - entity, status)
            entity = new
            if found and stop_on_detection:
                return entity, k
        return entity, None
