"""rerun recordings: what the robot saw and did, one ``.rrd`` file per job.

rerun is imported lazily and always driven through an explicit ``RecordingStream`` held by
a :class:`Recorder`, never the global stream, so parallel sweep jobs never mix. Entity
paths are stable so recordings of different runs can be compared:

* ``world/robot``, ``world/objects/<i>`` - poses (boxes/spheres) on the ``sim_time`` timeline,
* ``scan/points`` (3-D points in the robot frame) and ``scan/range`` (range image),
* ``plan/...`` - planned vs observed effect per executed step, on the ``step`` timeline,
* ``search/tree`` - a planner's search tree.

A disabled recorder (``Recorder(None)``) accepts every call and does nothing, so callers
never branch on whether recording is on.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from affexp.types import GroundTruth, Observation


class Recorder:
    """A thin, typed wrapper around one ``rerun.RecordingStream``."""

    def __init__(self, stream: Any | None, path: Path | None = None):
        self.stream = stream
        self.path = path

    @classmethod
    def to_file(cls, path: str | Path, application_id: str = "affexp", recording_id: str | None = None) -> "Recorder":
        import rerun as rr

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        stream = rr.RecordingStream(application_id, recording_id=recording_id or path.stem)
        stream.save(str(path))
        return cls(stream, path)

    @classmethod
    def disabled(cls) -> "Recorder":
        return cls(None)

    @property
    def enabled(self) -> bool:
        return self.stream is not None

    # ------------------------------------------------------------------ time
    def set_time(self, timeline: str, *, seconds: float | None = None, sequence: int | None = None) -> None:
        if self.stream is None:
            return
        if seconds is not None:
            self.stream.set_time(timeline, duration=float(seconds))
        else:
            self.stream.set_time(timeline, sequence=int(sequence or 0))

    def log(self, path: str, archetype: Any, static: bool = False) -> None:
        if self.stream is not None:
            self.stream.log(path, archetype, static=static)

    def rr(self) -> Any:
        """The ``rerun`` module, for callers that build archetypes themselves."""
        import rerun as rr

        return rr

    # ------------------------------------------------------------ high level
    def log_observation(self, obs: "Observation", prefix: str = "scan") -> None:
        if self.stream is None:
            return
        import rerun as rr

        pts = obs.points().reshape(-1, 3)
        hit = (obs.ranges < obs.max_range).ravel()
        self.stream.log(f"{prefix}/points", rr.Points3D(pts[hit], radii=0.005))
        self.stream.log(f"{prefix}/range", rr.DepthImage(np.asarray(obs.ranges, dtype=np.float32), meter=1.0))
        self.stream.log(f"{prefix}/tension", rr.Scalars(float(obs.tension)))

    def log_ground_truth(self, gt: "GroundTruth", robot_size: tuple[float, float, float] = (0.45, 0.33, 0.47)) -> None:
        if self.stream is None:
            return
        import rerun as rr

        x, y, yaw = gt.robot_pose
        q = (0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2)))  # rerun wants xyzw
        self.stream.log("world/robot", rr.Boxes3D(centers=[(x, y, robot_size[2] / 2)], sizes=[robot_size],
                                                  quaternions=[q], colors=[(80, 120, 200)]))
        for i, o in enumerate(gt.objects):
            w, qx, qy, qz = o.quaternion
            color = (230, 160, 40) if gt.held == i else (200, 80, 80)
            if o.shape == "sphere":
                self.stream.log(f"world/objects/{i}", rr.Ellipsoids3D(centers=[o.position],
                                                                      half_sizes=[[o.size[0] / 2] * 3], colors=[color]))
            else:
                self.stream.log(f"world/objects/{i}", rr.Boxes3D(centers=[o.position], sizes=[o.size],
                                                                 quaternions=[(qx, qy, qz, w)], colors=[color]))

    def flush(self) -> None:
        if self.stream is not None:
            self.stream.flush()
