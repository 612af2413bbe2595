"""Running a drawn scene's witness in the simulator: does the plan really reach the goal?

A witness *reaches the goal* when, after some prefix of it, both hold:

* the ground truth says so (the goal's ``success:`` criteria, :mod:`affexp.execution.outcomes`), and
* the goal's own terms hold on what the robot really perceives then (entity terms on the
  perceived entity, effect terms on perceived minus start entity).

The second condition makes every positive solvable by a planner with a perfect model: the
goal the planner is given is satisfied at the end of the witness. The kept witness is the
shortest such prefix. A scene whose start already satisfies the goal is no test and is
rejected, positive or negative; so is a negative that a probe plan (every single action)
solves.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from affexp.errors import ConfigError
from affexp.execution.outcomes import Execution, SuccessCriteria, judge
from affexp.planning.goals import Goal
from affexp.protocols import FeatureExtractor, Simulator
from affexp.simulators.spec import RobotSpec
from affexp.types import GroundTruth, Scene


@dataclass(frozen=True)
class Verdict:
    """``ok``: keep the scene; ``witness``: the shortest working plan (positives); ``reason``: why not."""

    ok: bool
    witness: tuple[str, ...] = ()
    reason: str = ""


class Verifier:
    """Checks scenes of one goal with one simulator and extractor."""

    def __init__(self, simulator: Simulator, extractor: FeatureExtractor, goal: Goal,
                 criteria: SuccessCriteria, robot: RobotSpec, seed: int = 0):
        self.sim, self.extractor, self.goal, self.criteria, self.robot = simulator, extractor, goal, criteria, robot
        self.seed = seed

    def _perceive(self) -> np.ndarray:
        return np.asarray(self.extractor.transform([self.sim.observe()])[0], dtype=np.float64)

    def _reset(self, scene: Scene) -> tuple[GroundTruth, np.ndarray] | None:
        try:
            start = self.sim.reset(scene, seed=self.seed)
        except ConfigError:
            return None   # overlapping or out-of-world draw
        return start, self._perceive()

    def _holds(self, start: GroundTruth, start_entity: np.ndarray, actions: Sequence[str],
               after: Sequence[GroundTruth], entity: np.ndarray) -> bool:
        if not bool(self.goal.satisfied(entity[None, :], (entity - start_entity)[None, :])[0]):
            return False
        return judge(self.criteria, Execution(start, tuple(actions), tuple(after)), self.robot).success

    def start_satisfies(self, scene: Scene) -> bool | None:
        """Whether the goal already holds at the start (None: the scene cannot be built)."""
        began = self._reset(scene)
        if began is None:
            return None
        start, entity = began
        return bool(self.goal.satisfied(entity[None, :], np.zeros((1, entity.size)))[0]) or \
            judge(self.criteria, Execution(start, (), ()), self.robot).success

    def run(self, scene: Scene, plan: Sequence[str]) -> tuple[str, ...] | None:
        """The shortest prefix of ``plan`` that reaches the goal, or None."""
        began = self._reset(scene)
        if began is None:
            return None
        start, start_entity = began
        after: list[GroundTruth] = []
        for k, action in enumerate(plan):
            gt = self.sim.act(action)
            if gt.unstable:
                return None
            after.append(gt)
            if self._holds(start, start_entity, plan[:k + 1], after, self._perceive()):
                return tuple(plan[:k + 1])
        return None

    def check_positive(self, scene: Scene, plans: Sequence[Sequence[str]]) -> Verdict:
        at_start = self.start_satisfies(scene)
        if at_start is None:
            return Verdict(False, reason="cannot be built")
        if at_start:
            return Verdict(False, reason="the goal holds at the start")
        for plan in plans:
            got = self.run(scene, plan)
            if got is not None:
                return Verdict(True, got)
        return Verdict(False, reason="no candidate plan reaches the goal")

    def check_negative(self, scene: Scene, probes: Sequence[Sequence[str]] = ()) -> Verdict:
        """Keep a negative whose goal holds neither at the start nor after any of ``probes``
        (short plans run in the simulator: a family's reasoning about what the goal needs
        is checked against the physics, not trusted)."""
        at_start = self.start_satisfies(scene)
        if at_start is None:
            return Verdict(False, reason="cannot be built")
        if at_start:
            return Verdict(False, reason="the goal holds at the start")
        for plan in probes:
            if self.run(scene, plan) is not None:
                return Verdict(False, reason=f"{' '.join(plan)} reaches the goal")
        return Verdict(True)
