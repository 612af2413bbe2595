"""A Hydra multirun sweep is one MLflow parent run with one finished child run per job."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from mlflow.tracking import MlflowClient
from readme_metrics import missing_metrics, readme_metrics

AFFEXP = Path(sys.executable).with_name("affexp")


def test_four_job_sweep_on_two_parallel_workers(tmp_path):
    env = {**os.environ, "AFFEXP_CACHE": str(tmp_path / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    args = ["-m", "debug=kinematic", "stages=[collect,learn]", "collect.settings=6",
            "clusterer.n_clusters=2,3", "classifier=svm,knn",
            "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "recording.enabled=false"]
    out = subprocess.run([str(AFFEXP), *args], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]

    client = MlflowClient(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    exp = client.get_experiment_by_name("affexp")
    runs = client.search_runs([exp.experiment_id])
    parents = [r for r in runs if r.data.tags.get("sweep") == "parent"]
    assert len(parents) == 1 and parents[0].info.status == "FINISHED"
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert len(children) == 4
    assert all(c.info.status == "FINISHED" for c in children)
    combos = {(c.data.params["clusterer.n_clusters"], c.data.params["classifier.name"]) for c in children}
    assert combos == {("2", "svm"), ("2", "knn"), ("3", "svm"), ("3", "knn")}
    # The four jobs share one collection (same collect config): one dataset in the stage cache.
    datasets = [d for d in (tmp_path / "cache" / "collect").iterdir() if d.is_dir()]
    assert len(datasets) == 1
    assert len({c.data.tags.get("overrides") for c in children}) == 4
    # Parallel jobs print whole blocks, each headed by its job number and overrides.
    blocks = out.stdout.split("== job ")[1:]
    assert sorted(b[0] for b in blocks) == ["0", "1", "2", "3"]
    assert all(b.count("learned affordances") == 1 and "clusterer.n_clusters=" in b.splitlines()[0] for b in blocks)
    # Children are named by their swept overrides; the parent by the sweep, with its definition as params.
    assert {c.info.run_name for c in children} == {f"clusterer.n_clusters={k} classifier={c}"
                                                    for k in (2, 3) for c in ("svm", "knn")}
    parent = parents[0]
    assert parent.info.run_name == "sweep clusterer.n_clusters=2,3 classifier=svm,knn"
    assert parent.data.params == {"debug": "kinematic", "stages": "[collect,learn]", "collect.settings": "6",
                                  "clusterer.n_clusters": "2,3", "classifier": "svm,knn", "hydra/launcher": "joblib",
                                  "hydra.launcher.n_jobs": "2", "recording.enabled": "false"}
    assert "mlflow.source.name" in parent.data.tags
    assert not missing_metrics(readme_metrics("sweep parent"), set(parent.data.metrics))
    # The one integer swept key is the parent's step: each child's metrics at step k, per classifier.
    assert parent.data.tags["sweep.step"] == "clusterer.n_clusters"
    for clf in ("svm", "knn"):
        history = client.get_metric_history(parent.info.run_id, f"{clf}/learn/n_classes/lift")
        by_k = {c.data.params["clusterer.n_clusters"]: c.data.metrics["learn/n_classes/lift"] for c in children
                if c.data.params["classifier.name"] == clf}
        assert {str(m.step): m.value for m in history} == by_k


def test_a_failed_job_is_a_failed_child_and_the_others_still_run(tmp_path):
    env = {**os.environ, "AFFEXP_CACHE": str(tmp_path / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    args = ["-m", "debug=kinematic", "stages=[collect]", "collect.settings=2", "recording.enabled=false",
            "seed=-1,0"]
    out = subprocess.run([str(AFFEXP), *args], cwd=tmp_path, capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 1
    assert "affexp: error: seed must be a non-negative integer, got -1" in out.stderr
    assert "Traceback" not in out.stderr
    client = MlflowClient(f"sqlite:///{tmp_path / 'runs' / 'mlflow.db'}")
    runs = client.search_runs([client.get_experiment_by_name("affexp").experiment_id])
    status = {r.data.params.get("seed", r.data.tags.get("sweep")): r.info.status for r in runs}
    children = {r.data.tags.get("overrides").split("seed=")[-1]: r.info.status
                for r in runs if r.data.tags.get("sweep") != "parent"}
    assert children == {"-1": "FAILED", "0": "FINISHED"}, status
    assert [r.info.status for r in runs if r.data.tags.get("sweep") == "parent"] == ["FAILED"]
