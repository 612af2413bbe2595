"""One Hydra job = one MLflow run (params, tags, config artifact) and one .rrd beside it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

AFFEXP = Path(sys.executable).with_name("affexp")


def _affexp(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    full_env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache"), **env}
    full_env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.run([str(AFFEXP), *args], cwd=cwd, capture_output=True, text=True, env=full_env,
                          timeout=600)


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("job")
    out = _affexp(["debug=kinematic", "stages=[collect]", "collect.settings=3", "seed=3"], cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    return cwd, out


def _only_run(cwd: Path):
    client = MlflowClient(f"sqlite:///{cwd / 'runs' / 'mlflow.db'}")
    exp = client.get_experiment_by_name("affexp")
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 1
    return client, runs[0]


def test_a_job_is_one_finished_mlflow_run_with_flat_params_and_tags(job):
    cwd, _ = job
    client, run = _only_run(cwd)
    assert run.info.status == "FINISHED"
    assert run.data.params["seed"] == "3"
    assert run.data.params["clusterer.name"] == "kmeans"
    assert run.data.params["simulator.name"] == "kinematic"
    assert run.data.params["collect.settings"] == "3"
    assert "collect.settings=3" in run.data.tags["overrides"]
    assert run.data.tags["clusterer"] == "kmeans"
    assert run.info.run_name == run.data.tags["mlflow.runName"] == "debug=kinematic stages=[collect] collect.settings=3 seed=3"
    assert len(run.data.tags.get("mlflow.source.git.commit", "0" * 40)) == 40
    assert run.data.tags["mlflow.source.name"] == "affexp" and run.data.tags["mlflow.source.type"] == "LOCAL"
    assert any(k.startswith("collect/") for k in run.data.metrics)


def test_the_config_and_the_recording_are_attached(job):
    cwd, out = job
    client, run = _only_run(cwd)
    hydra_files = {a.path for a in client.list_artifacts(run.info.run_id, "hydra")}
    assert {"hydra/config.yaml", "hydra/overrides.yaml"} <= hydra_files
    assert [a.path for a in client.list_artifacts(run.info.run_id, "rerun")] == ["rerun/recording.rrd"]
    rrds = list((cwd / "runs").glob("20*/*/recording.rrd"))  # the job's own folder, not the artifact copy
    assert len(rrds) == 1 and rrds[0].stat().st_size > 1000
    assert "mlflow ui --backend-store-uri" in out.stdout and "127.0.0.1" in out.stdout
    assert f"rerun {rrds[0]}" in out.stdout


def test_a_config_error_found_by_a_stage_leaves_no_run_and_no_cache_folder(tmp_path):
    # A parameter the simulator does not take is found when the collect stage builds it; the
    # job stops in one line before anything is recorded (no FAILED run, no empty stage folder).
    out = _affexp(["debug=kinematic", "stages=[collect]", "collect.settings=2", "+simulator.bogus=1"], tmp_path)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1].startswith("affexp: error: simulator 'kinematic' has no parameter 'bogus'")
    db = tmp_path / "runs" / "mlflow.db"
    if db.exists():
        client = MlflowClient(f"sqlite:///{db}")
        exp = client.get_experiment_by_name("affexp")
        assert exp is None or client.search_runs([exp.experiment_id]) == []
    collect_dirs = tmp_path / "cache" / "collect"
    assert not collect_dirs.exists() or not any(collect_dirs.iterdir())
