"""A job's .rrd, read back with the rerun SDK: stable entity paths, z-up, a transform per robot
pose that puts the scans where the world is, no collection index on execution data, and the
default blueprint."""

from __future__ import annotations

import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

import rerun.chunk as rr_chunk  # the reading API (the test extra asks for a rerun-sdk that has it)

AFFEXP = Path(sys.executable).with_name("affexp")
BOX = {"centre": (1.0, 0.7), "size": 0.3}  # beside the robot's path: every scan sees it, nothing moves it


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    cwd = tmp_path_factory.mktemp("recording")
    scenarios = cwd / "scenes.yaml"
    (x, y), s = BOX["centre"], BOX["size"]
    scenarios.write_text("scenarios:\n  - name: box-beside\n    goal: advance\n    scene: {objects: "
                         f"[{{shape: box, size: [{s}, {s}, {s}], position: [{x}, {y}], mass: 6.0}}]}}\n")
    env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    out = subprocess.run([str(AFFEXP), "debug=kinematic", f"execute.scenarios={scenarios}",
                          "collect.record_interactions=2"], cwd=cwd, capture_output=True, text=True, env=env,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return next(cwd.glob("runs/20*/*/recording.rrd"))


def _rows(path: Path) -> dict[str, list[dict]]:
    """Every logged row per entity path: {column: value} with the timelines it was logged on."""
    rows: dict[str, list[dict]] = defaultdict(list)
    for chunk in rr_chunk.RrdReader(path).stream():
        rows[chunk.entity_path].extend(chunk.to_record_batch().to_pylist())
    return rows


def _column(row: dict, suffix: str):
    return next(v for k, v in row.items() if k.endswith(suffix))


def test_entity_paths_and_blueprint(recording):
    reader = rr_chunk.RrdReader(recording)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1  # the default layout ships with the data
    paths = set(_rows(recording))
    assert {"/world", "/world/robot", "/world/robot/body", "/world/robot/scan", "/world/objects/0",
            "/scan/range", "/scan/tension", "/search/tree/nodes", "/search/tree/edges", "/plan/log",
            "/plan/effect/encoder_translation/planned", "/plan/effect/encoder_translation/observed",
            "/collect/before/points", "/collect/after/range", "/collect/world/robot"} <= paths, sorted(paths)
    assert "/scan/points" not in paths  # scans live under the robot's transform now


def test_world_is_z_up_and_execution_data_carries_no_collection_index(recording):
    rows = _rows(recording)
    world = rows["/world"]
    assert any("ViewCoordinates" in k and v is not None for r in world for k, v in r.items())
    executed = [r for p, rs in rows.items() if p.startswith(("/world/", "/plan/", "/scan/")) for r in rs]
    assert executed and all(r.get("interaction") is None for r in executed)
    replayed = rows["/collect/before/points"]
    assert replayed and all(r.get("interaction") is not None for r in replayed)


def test_a_transform_per_robot_pose_puts_the_scan_where_the_box_is(recording):
    rows = _rows(recording)
    poses = sorted(((r["sim_time"], _column(r, "Transform3D:translation")[0], _column(r, "rotation_axis_angle")[0])
                    for r in rows["/world/robot"] if r.get("sim_time") is not None), key=lambda p: p[0])
    assert len({tuple(np.round(t, 3)) for _, t, _ in poses}) > 1  # the robot moved: several poses
    (bx, by), half = BOX["centre"], BOX["size"] / 2
    checked = 0
    for scan in rows["/world/robot/scan"]:
        t = scan["sim_time"]
        _, trans, rot = max((p for p in poses if p[0] <= t), key=lambda p: p[0])  # the pose at scan time
        yaw = rot["angle"] * np.sign(rot["axis"][2])
        pts = np.asarray(_column(scan, "Points3D:positions"), dtype=float)
        c, s = np.cos(yaw), np.sin(yaw)
        world = pts @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.asarray(trans)
        above = world[world[:, 2] > 0.03]  # not the floor: the box is all there is to see
        if np.linalg.norm(trans[:2]) < 0.05 or len(above) < 20:
            continue
        inside = (np.abs(above[:, 0] - bx) <= half + 0.03) & (np.abs(above[:, 1] - by) <= half + 0.03)
        assert inside.mean() > 0.95, (t, trans, above[~inside][:5])
        checked += 1
    assert checked >= 1  # at least one scan taken after the robot had moved


def test_after_a_turn_the_scan_still_lands_on_the_box(tmp_path):
    """The recorder with a real simulator: turn left, move, scan; the points, placed by the
    logged robot pose (yaw included), fall on the box's world position."""
    from affexp.recording import Recorder
    from affexp.simulators.kinematic import KinematicSimulator
    from affexp.types import Scene, SceneObject

    rec = Recorder.to_file(tmp_path / "turn.rrd")
    sim = KinematicSimulator(scanner={"rows": 60, "cols": 60, "noise_sigma": 0.0})
    sim.set_recorder(rec)
    box = SceneObject(shape="box", size=(0.3, 0.3, 0.3), position=(0.5, 1.2), mass=6.0)
    sim.reset(Scene(objects=(box,)), seed=0)
    sim.act("turn-left")
    sim.act("move-forward")
    truth = sim.act("turn-left")
    sim.observe()
    rec.flush()
    rec.stream.disconnect()
    rows = _rows(tmp_path / "turn.rrd")
    pose = max(rows["/world/robot"], key=lambda r: r["sim_time"])
    trans, rot = _column(pose, "translation")[0], _column(pose, "rotation_axis_angle")[0]
    yaw = rot["angle"] * np.sign(rot["axis"][2])
    assert abs(yaw - truth.robot_pose[2]) < 1e-6 and abs(yaw) > 1.0  # two 45-degree turns
    pts = np.asarray(_column(rows["/world/robot/scan"][-1], "Points3D:positions"), dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    world = pts @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) + np.asarray(trans)
    above = world[world[:, 2] > 0.03]
    assert len(above) > 20
    assert np.all(np.abs(above[:, :2] - (0.5, 1.2)) <= 0.15 + 0.02)
