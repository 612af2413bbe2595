"""A few collected interactions, replayed into a rerun recording.

Workers cannot share the job's ``RecordingStream``, so after collection the first
instances are replayed here: the setting is rebuilt from its stored scene and simulator
seed (collection is deterministic, so the replayed motion is the collected one), the
simulator logs the motion on ``sim_time``, and the *stored* scans before and after are
logged under ``collect/before`` and ``collect/after`` on the ``interaction`` timeline.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from affexp.data.dataset import Dataset
from affexp.recording import Recorder
from affexp.simulators.behaviours import perform


def record_interactions(dataset: Dataset, simulator_cfg: Mapping[str, Any], recorder: Recorder, count: int) -> int:
    """Replay the first ``count`` instances of ``dataset`` into ``recorder``; returns how many."""
    if not recorder.enabled or count <= 0 or not dataset.manifest.get("has_raw", True) or len(dataset) == 0:
        return 0
    from affexp import registry

    rr = recorder.rr()
    sim = registry.build("simulator", dict(simulator_cfg))
    replay = recorder.prefixed("collect")  # its world apart from the executions' world/
    try:
        n = min(count, len(dataset))
        for i in range(n):
            s = int(dataset.setting[i])
            action = str(dataset.actions[i])
            before, after = dataset.raw(i)
            recorder.set_time("interaction", sequence=i)
            recorder.log("collect/action", rr.TextLog(f"setting {s}: {action}"))
            recorder.log_observation(before, prefix="collect/before")
            sim.set_recorder(None)
            sim.reset(dataset.scenes[s], seed=int(dataset.sim_seeds[s]))
            sim.restore_state(sim.save_state())  # as in collection: every action starts from a restore
            sim.set_recorder(replay)
            perform(sim, action)
            recorder.set_time("interaction", sequence=i)
            recorder.log_observation(after, prefix="collect/after")
        recorder.reset_time()  # later stages' data must not carry the last interaction's index
        recorder.flush()
    finally:
        sim.close()
    return n
