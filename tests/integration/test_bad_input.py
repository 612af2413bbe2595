"""Bad input through the real CLI: each is one line on stderr, a non-zero exit, nothing written over."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

AFFEXP = Path(sys.executable).with_name("affexp")


def _affexp(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.run([str(AFFEXP), *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=600)


#: Progress lines a stage may print before it meets the problem (affexp/progress.py).
PROGRESS = ("collect:", "learn:", "plan:", "execute:", "benchmark:", "sequences:")


def _one_line_error(out: subprocess.CompletedProcess, *needles: str) -> str:
    """One ``affexp: error:`` line, last on stderr; before it at most the stages' progress lines."""
    assert out.returncode != 0, out.stdout[-2000:]
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert lines and "Traceback" not in out.stderr, out.stderr[-3000:]
    assert lines[-1].startswith("affexp: error: "), out.stderr[-3000:]
    assert all(ln.startswith(PROGRESS) for ln in lines[:-1]), out.stderr[-3000:]
    for needle in needles:
        assert needle in lines[-1], lines[-1]
    return lines[-1]


CONFIG_MISTAKES = [
    (["clusterer=kmeens"], ["unknown clusterer 'kmeens'", "kmeans", "agglomerative"]),
    (["simulator=bullet"], ["unknown simulator 'bullet'", "dart", "kinematic"]),
    (["clusterer.nclusters=3"], ["unknown config key 'clusterer.nclusters'"]),
    (["clusterer.n_clusters=abc"], ["clusterer.n_clusters must be a positive integer", "'abc'"]),
    (["clusterer.n_clusters=-3"], ["clusterer.n_clusters must be a positive integer", "-3"]),
    (["planner.max_depth=0"], ["planner.max_depth must be an integer >= 1"]),
    (["goal=fly"], ["unknown goal 'fly'", "advance", "lift"]),
    (["goal.effect=[{feature:encoder.translation,target:1.2,tolerance:0}]"], ["tolerance", "> 0"]),
    (["goal.effect=[{feature:encoder.speed,target:1.0}]"], ["unknown feature 'encoder.speed'", "encoder.translation"]),
    (["goal.effect=[]"], ["goal"]),
    (["stages=[collect,dream]"], ["unknown stage", "dream"]),
    (["hydra/launcher=submitit_slurm"], ["unknown hydra/launcher 'submitit_slurm'", "affexp[submitit]"]),
    (["tracking.uri=http://127.0.0.1:9", "stages=[collect]"], ["MLflow server http://127.0.0.1:9 is unreachable"]),
]


@pytest.mark.parametrize("args,needles", CONFIG_MISTAKES, ids=[a[0].split("=")[0] + "=" + a[0].split("=")[1][:12]
                                                                for a, _ in CONFIG_MISTAKES])
def test_config_mistakes_are_one_line_errors_and_write_nothing(tmp_path, args, needles):
    out = _affexp(["debug=kinematic", *args], tmp_path)
    _one_line_error(out, *needles)
    assert not (tmp_path / "cache").exists()
    assert not list(tmp_path.glob("runs/*.db"))  # no MLflow run was started


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """A small dataset and model from the kinematic world, and the folder they were made in."""
    cwd = tmp_path_factory.mktemp("learned")
    out = _affexp(["debug=kinematic", "stages=[collect,learn]", "recording.enabled=false"], cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    dataset = next((cwd / "cache" / "collect").glob("*/manifest.json")).parent
    model = next((cwd / "cache" / "learn").glob("*/model.affexp"))
    return cwd, dataset, model


def _scenario_file(path: Path, objects: str) -> Path:
    path.write_text(f"scenarios:\n  - name: bad\n    goal: advance\n    scene: {{objects: [{objects}]}}\n")
    return path


@pytest.mark.parametrize("objects,needle", [
    ("{shape: box, size: [0.3, 0.3, 0.3], position: [0.0, 0.0]}", "overlap"),
    ("{shape: box, size: [0.2, 0.2, 0.2], position: [9.0, 0.0]}", "outside"),
    ("{shape: cone, size: [0.2], position: [0.8, 0.0]}", "unknown object shape 'cone'"),
    ("{shape: sphere, size: [-0.2], position: [0.8, 0.0]}", "must be positive"),
])
def test_bad_scenarios_are_one_line_errors(learned, tmp_path, objects, needle):
    _, _, model = learned
    scen = _scenario_file(tmp_path / "scen.yaml", objects)
    out = _affexp(["debug=kinematic", "stages=[execute]", f"inputs.model={model}", f"execute.scenarios={scen}"],
                  tmp_path)
    line = _one_line_error(out, needle)
    assert "scen" in line or "object" in line
    assert not list(tmp_path.glob("runs/20*/*/results.jsonl"))


def test_a_truncated_model_file_is_reported_and_left_alone(learned, tmp_path):
    _, _, model = learned
    bad = tmp_path / "model.affexp"
    data = model.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    before = bad.read_bytes()
    out = _affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={bad}"], tmp_path)
    _one_line_error(out, "model.affexp")
    assert bad.read_bytes() == before


def test_an_altered_model_file_is_reported(learned, tmp_path):
    _, _, model = learned
    bad = tmp_path / "model.affexp"
    data = bytearray(model.read_bytes())
    data[-100] ^= 0xFF
    bad.write_bytes(bytes(data))
    out = _affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={bad}"], tmp_path)
    _one_line_error(out, "model.affexp")


def test_a_model_whose_layout_does_not_match_the_extractor(learned, tmp_path):
    _, _, model = learned
    out = _affexp(["debug=kinematic", "stages=[plan]", f"inputs.model={model}", "features.grid=[15,15]"], tmp_path)
    _one_line_error(out, "layout")


def test_a_truncated_or_altered_dataset_is_reported_by_name(learned, tmp_path):
    _, dataset, _ = learned
    copy = tmp_path / "dataset"
    shutil.copytree(dataset, copy)
    manifest = copy / "manifest.json"
    manifest.write_text(manifest.read_text().replace('"settings"', '"settingz"', 1))
    out = _affexp(["debug=kinematic", "stages=[collect]", f"inputs.dataset={copy}"], tmp_path)
    _one_line_error(out, "manifest.json")

    shutil.rmtree(copy)
    shutil.copytree(dataset, copy)
    entities = copy / "store.zarr" / "entities" / "c" / "0" / "0"  # the first block's shard
    entities.write_bytes(entities.read_bytes()[:-100])
    out = _affexp(["debug=kinematic", "stages=[collect]", f"inputs.dataset={copy}"], tmp_path)
    _one_line_error(out, "entities/c/0/0")

    shutil.rmtree(copy)
    shutil.copytree(dataset, copy)
    effects = copy / "store.zarr" / "effects" / "c" / "0" / "0" / "0"
    data = bytearray(effects.read_bytes())
    data[len(data) // 3] ^= 0xFF  # same size: only the chunk checksums can tell, when learning reads it
    effects.write_bytes(bytes(data))
    out = _affexp(["debug=kinematic", "stages=[collect,learn]", f"inputs.dataset={copy}"], tmp_path)
    _one_line_error(out, "effects")
