"""A copied checkout writes only into itself: copy a project folder with its MLflow store,
run a job in the copy, and the original is byte for byte unchanged while the copy's store
reads and writes its own artifacts."""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from mlflow.tracking import MlflowClient

from affexp.stages.model_ref import load_model_ref

AFFEXP = Path(sys.executable).with_name("affexp")
JOB = ["debug=kinematic", "stages=[collect,learn]", "collect.settings=4", "recording.enabled=false",
       "tracking.register_model=true"]


def _affexp(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ}
    env.pop("MLFLOW_TRACKING_URI", None)
    env.pop("AFFEXP_CACHE", None)  # the cache is the checkout's own runs/cache
    return subprocess.run([str(AFFEXP), *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=600)


def _snapshot(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _run_id(stdout: str) -> str:
    return re.search(r"^MLflow run ([0-9a-f]{32})", stdout, re.M).group(1)


def test_a_copied_checkout_writes_only_into_itself(tmp_path):
    original, copy = tmp_path / "original", tmp_path / "copy"
    original.mkdir()
    first = _affexp(JOB, original)
    assert first.returncode == 0, first.stderr[-3000:]
    old_run = _run_id(first.stdout)
    shutil.copytree(original, copy)
    before = _snapshot(original)

    second = _affexp([*JOB, "seed=1"], copy)  # a new collection and model, logged and registered
    assert second.returncode == 0, second.stderr[-3000:]
    assert "was copied or moved" in second.stderr and str(copy / "runs" / "mlartifacts") in second.stderr
    assert _snapshot(original) == before

    client = MlflowClient(f"sqlite:///{copy / 'runs' / 'mlflow.db'}")
    exp = client.get_experiment_by_name("affexp")
    assert exp.artifact_location == (copy / "runs" / "mlartifacts").as_uri()
    runs = client.search_runs([exp.experiment_id])
    assert {r.info.run_id for r in runs} == {old_run, _run_id(second.stdout)}
    for r in runs:
        assert r.info.artifact_uri.startswith((copy / "runs" / "mlartifacts").as_uri() + "/")
    for m in client.search_logged_models([exp.experiment_id]):
        assert m.artifact_location.startswith((copy / "runs" / "mlartifacts").as_uri() + "/")
    for v in client.search_model_versions("name = 'affexp-affordances'"):
        assert v.source.startswith((copy / "runs" / "mlartifacts").as_uri() + "/")

    # With the original gone, the copy still loads the run it inherited, from its own files.
    shutil.move(original, tmp_path / "elsewhere")
    cfg = {"tracking": {"uri": f"sqlite:///{copy / 'runs' / 'mlflow.db'}"}}
    assert load_model_ref(f"runs:/{old_run}/model", cfg).hash == load_model_ref("models:/affexp-affordances/1", cfg).hash
