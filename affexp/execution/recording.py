"""rerun logging of executions: robot and object motion, planned vs observed effect per step.

Every scenario restarts the simulator's clock at zero, so the recorder handed to the
simulator shifts ``sim_time`` by the time already used by earlier scenarios: the
executions then play one after another on the ``sim_time`` timeline instead of on top of
each other. A ``scenario`` timeline numbers them too. Per executed step (``step``
timeline, counted over the whole job) the planned and observed effects are logged under
``plan/``: every scalar feature (encoders, rope tension) as two scalar series, the
``scan.mean`` grid (when the layout has one) as two images, and a text line with the
action, the planned effect id and the monitor's verdict.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from affexp.features.layout import FeatureLayout
from affexp.recording import Recorder


class ShiftedRecorder(Recorder):
    """A :class:`Recorder` on the same stream whose ``sim_time`` is shifted by ``offset``."""

    def __init__(self, base: Recorder, offset: float = 0.0):
        super().__init__(base.stream, base.path, base.prefix)
        self.offset = offset
        self.latest = 0.0

    def set_time(self, timeline: str, *, seconds: float | None = None, sequence: int | None = None) -> None:
        if timeline == "sim_time" and seconds is not None:
            self.latest = max(self.latest, float(seconds))
            seconds = float(seconds) + self.offset
        super().set_time(timeline, seconds=seconds, sequence=sequence)


class ExecutionRecorder:
    """Logs the executions of one job; a disabled base recorder makes every call a no-op."""

    #: Gap (simulated seconds) left on ``sim_time`` between two scenarios.
    GAP = 1.0

    def __init__(self, base: Recorder, layout: FeatureLayout, on_step: Callable[[str], None] | None = None):
        self.base = base
        #: Told about every executed step (the stage's progress), recording or not.
        self.on_step = on_step
        self.layout = layout
        self.scalars = [b.kind for b in layout.blocks if not b.shape]
        self.grid = next((b.kind for b in layout.blocks if b.kind == "scan.mean"), None)
        self._offset = 0.0
        self._step = 0
        self._current: ShiftedRecorder | None = None

    @property
    def enabled(self) -> bool:
        return self.base.enabled

    def start_scenario(self, index: int, name: str) -> Recorder:
        """The recorder to give the simulator for scenario ``index``."""
        if self._current is not None:
            self._offset += self._current.latest + self.GAP
        self.base.reset_time()  # no timeline of an earlier stage (collection's interaction) sticks
        self._current = ShiftedRecorder(self.base, self._offset)
        self._current.set_time("scenario", sequence=index)
        if self.enabled:
            rr = self.base.rr()
            self._current.set_time("sim_time", seconds=0.0)
            self.base.log("plan/log", rr.TextLog(f"scenario {index}: {name}"))
        return self._current

    def log_step(self, scenario: int, plan_index: int, step: int, action: str, planned_id: int,
                 planned: np.ndarray, observed: np.ndarray, status: str) -> None:
        """One executed step: the effect the plan predicted next to the one perceived."""
        self._step += 1
        if self.on_step is not None:
            self.on_step(f"scenario {scenario} step {step}: {action}, monitor {status}")
        if not self.enabled or self._current is None:
            return
        rec = self._current
        rr = rec.rr()
        rec.set_time("step", sequence=self._step)
        rec.set_time("scenario", sequence=scenario)
        for kind in self.scalars:
            i = self.layout.slice(kind).start
            name = kind.replace(".", "_")
            rec.log(f"plan/effect/{name}/planned", rr.Scalars(float(planned[i])))
            rec.log(f"plan/effect/{name}/observed", rr.Scalars(float(observed[i])))
        if self.grid is not None:
            rec.log("plan/effect/scan_mean/planned", rr.Tensor(self.layout.grid(self.grid, planned).astype(np.float32)))
            rec.log("plan/effect/scan_mean/observed", rr.Tensor(self.layout.grid(self.grid, observed).astype(np.float32)))
        level = "INFO" if status == "ok" else "WARN"
        rec.log("plan/log", rr.TextLog(f"scenario {scenario} plan {plan_index} step {step}: {action} "
                                        f"(planned effect {planned_id}) monitor {status}", level=level))

    def log_text(self, text: str, level: str = "INFO") -> None:
        if self.enabled and self._current is not None:
            self._current.log("plan/log", self.base.rr().TextLog(text, level=level))
