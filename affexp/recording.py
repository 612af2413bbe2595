"""rerun recordings: what the robot saw and did, one ``.rrd`` file per job.

rerun is imported lazily and always driven through an explicit ``RecordingStream`` held by
a :class:`Recorder`, never the global stream, so parallel sweep jobs never mix. Entity
paths are stable so recordings of different runs can be compared:

* ``world`` - z-up (``ViewCoordinates``), in metres, on the ``sim_time`` timeline:
  ``world/robot`` a ``Transform3D`` per robot pose (x forward, y left, yaw about z) with
  ``world/robot/body`` (its box) and ``world/robot/scan`` (the scanned points, in the robot
  frame, so they sit where the robot stood when it scanned); ``world/objects/<i>`` boxes and
  spheres; ``world/magnet`` and ``world/rope`` (DART);
* ``scan/range`` (the range image) and ``scan/tension`` (rope tension);
* ``plan/...`` - planned vs observed effect per executed step, on the ``step`` timeline;
* ``search/tree`` - a planner's search tree;
* ``collect/...`` - replayed interactions (``interaction`` timeline): the same ``world/``
  tree under ``collect/world`` and the stored scans before and after (robot frame).

Every file carries a default blueprint (:func:`default_blueprint`), so ``rerun file.rrd``
opens on the world, the range image, planned vs observed effects and the search tree.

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

    def __init__(self, stream: Any | None, path: Path | None = None, prefix: str = ""):
        self.stream = stream
        self.path = path
        #: Prepended to every entity path (``collect`` for replayed interactions).
        self.prefix = prefix.strip("/")

    def prefixed(self, prefix: str) -> "Recorder":
        """A recorder on the same stream that logs everything under ``<prefix>/``."""
        return Recorder(self.stream, self.path, f"{self.prefix}/{prefix}" if self.prefix else prefix)

    @classmethod
    def to_file(cls, path: str | Path, application_id: str = "affexp", recording_id: str | None = None) -> "Recorder":
        import rerun as rr

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        stream = rr.RecordingStream(application_id, recording_id=recording_id or path.stem)
        stream.save(str(path), default_blueprint=default_blueprint())
        for space in ("world", "collect", "search"):
            stream.log(space, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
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

    def reset_time(self) -> None:
        """Forget every timeline's current value (so no stale index sticks to later data)."""
        if self.stream is not None:
            self.stream.reset_time()

    def log(self, path: str, archetype: Any, static: bool = False) -> None:
        if self.stream is not None:
            self.stream.log(f"{self.prefix}/{path}" if self.prefix else path, archetype, static=static)

    def rr(self) -> Any:
        """The ``rerun`` module, for callers that build archetypes themselves."""
        import rerun as rr

        return rr

    # ------------------------------------------------------------ high level
    def log_observation(self, obs: "Observation", prefix: str | None = None) -> None:
        """A scan: points under ``world/robot/scan`` (the robot's current pose places them
        in the world), the range image and tension under ``scan/``; with ``prefix``
        (replayed interactions) all three under ``<prefix>/``, in the robot frame."""
        if self.stream is None:
            return
        import rerun as rr

        pts = obs.points().reshape(-1, 3)
        hit = (obs.ranges < obs.max_range).ravel()
        points = f"{prefix}/points" if prefix else "world/robot/scan"
        prefix = prefix or "scan"
        self.log(points, rr.Points3D(pts[hit], radii=0.005, colors=[(60, 170, 90)]))
        self.log(f"{prefix}/range", rr.DepthImage(np.asarray(obs.ranges, dtype=np.float32), meter=1.0))
        self.log(f"{prefix}/tension", rr.Scalars(float(obs.tension)))

    def log_ground_truth(self, gt: "GroundTruth", robot_size: tuple[float, float, float] = (0.45, 0.33, 0.47)) -> None:
        if self.stream is None:
            return
        import rerun as rr

        x, y, yaw = gt.robot_pose
        self.log("world/robot", rr.Transform3D(translation=(float(x), float(y), 0.0),
                                                      rotation=rr.RotationAxisAngle(axis=(0, 0, 1), radians=float(yaw))))
        self.log("world/robot/body", rr.Boxes3D(centers=[(0.0, 0.0, robot_size[2] / 2)], sizes=[robot_size],
                                                       colors=[(80, 120, 200)]))
        for i, o in enumerate(gt.objects):
            w, qx, qy, qz = o.quaternion
            color = (230, 160, 40) if gt.held == i else (200, 80, 80)
            if o.shape == "sphere":
                self.log(f"world/objects/{i}", rr.Ellipsoids3D(centers=[o.position],
                                                                      half_sizes=[[o.size[0] / 2] * 3], colors=[color]))
            else:
                self.log(f"world/objects/{i}", rr.Boxes3D(centers=[o.position], sizes=[o.size],
                                                                 quaternions=[(qx, qy, qz, w)], colors=[color]))

    def flush(self) -> None:
        if self.stream is not None:
            self.stream.flush()


def default_blueprint() -> Any:
    """The layout ``rerun file.rrd`` opens on: the 3-D world (robot, objects, scan) beside
    the range image, planned vs observed effects over the executed steps, and the search
    tree; the collection replay and the text log on their own tabs."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Tabs(
            rrb.Horizontal(
                rrb.Spatial3DView(name="world", origin="world"),
                rrb.Vertical(
                    rrb.Spatial2DView(name="range image", origin="scan/range"),
                    rrb.TimeSeriesView(name="planned vs observed effects", origin="plan/effect"),
                    rrb.Spatial3DView(name="search tree", origin="search"),
                ),
                column_shares=[3, 2],
                name="execution",
            ),
            rrb.Horizontal(
                rrb.TensorView(name="scan.mean effect planned", origin="plan/effect/scan_mean/planned"),
                rrb.TensorView(name="scan.mean effect observed", origin="plan/effect/scan_mean/observed"),
                name="effect grids",
            ),
            rrb.Horizontal(
                rrb.Spatial3DView(name="collected scans", origin="collect"),
                rrb.Vertical(rrb.Spatial2DView(name="before", origin="collect/before/range"),
                             rrb.Spatial2DView(name="after", origin="collect/after/range")),
                name="collection",
            ),
            rrb.TextLogView(name="log", origin="plan/log"),
        ),
    )
