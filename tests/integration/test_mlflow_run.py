"""A ``debug=tiny`` job as an MLflow user sees it: the metrics the README names, standard tags,
the dataset as input, sequences as steps, and the model as an MLflow model that a fresh
process loads by ``models:/`` with plain ``mlflow.pyfunc`` and that predicts - and plans -
exactly as the planner's model does."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from mlflow.tracking import MlflowClient
from readme_metrics import missing_metrics, readme_metrics

from affexp.data import Dataset
from affexp.stages.model_ref import load_model_ref

AFFEXP = Path(sys.executable).with_name("affexp")
REGISTERED = "models:/affexp-affordances/1"


def _affexp(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.run([str(AFFEXP), *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=900)


def _run_id(stdout: str) -> str:
    return re.search(r"^MLflow run ([0-9a-f]{32})", stdout, re.M).group(1)


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("tiny")
    out = _affexp(["debug=tiny", "tracking.register_model=true"], cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    uri = f"sqlite:///{cwd / 'runs' / 'mlflow.db'}"
    client = MlflowClient(uri)
    run = client.get_run(_run_id(out.stdout))
    dataset = Dataset.load(re.search(r"^dataset\s+\S+\s+(\S+)$", out.stdout, re.M).group(1))
    return SimpleNamespace(cwd=cwd, out=out, uri=uri, client=client, run=run, dataset=dataset)


def test_every_metric_the_readme_names_is_logged(job):
    names = [n for row in ("collect", "learn", "execute", "execute, as steps") for n in readme_metrics(row)]
    assert len(names) > 40
    assert missing_metrics(names, set(job.run.data.metrics)) == []


def test_the_run_has_mlflows_standard_tags_and_is_named_by_its_overrides(job):
    tags = job.run.data.tags
    assert job.run.info.run_name == tags["mlflow.runName"] == "debug=tiny tracking.register_model=true"
    assert tags["mlflow.source.name"] == "affexp" and tags["mlflow.source.type"] == "LOCAL"
    head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                          cwd=Path(__file__).parent).stdout.strip()
    assert tags.get("mlflow.source.git.commit") == (head or None)
    assert "git_commit" not in tags


def test_the_dataset_is_the_runs_input(job):
    (inp,) = job.run.inputs.dataset_inputs
    ds = inp.dataset
    assert job.dataset.hash.startswith(ds.digest) and ds.name == "relation-instances"
    assert {t.key: t.value for t in inp.tags}["mlflow.data.context"] == "training"
    profile, source = json.loads(ds.profile), json.loads(ds.source)["tags"]
    assert profile["num_instances"] == len(job.dataset) == job.run.data.metrics["collect/instances"]
    assert profile["digest"] == job.dataset.hash
    assert source["settings"] == 12 and source["simulator"]["name"] == "dart" and source["seed"] == 0


def test_sequences_are_logged_as_steps(job):
    n = int(job.run.data.metrics["execute/all/scenarios"])
    rid = job.run.info.run_id
    success = job.client.get_metric_history(rid, "execute/scenario/success")
    assert sorted(m.step for m in success) == list(range(n))
    executed = {m.step: m.value for m in job.client.get_metric_history(rid, "execute/scenario/executed")}
    assert all(math.isnan(m.value) == (executed[m.step] == 0) for m in success)  # NaN: nothing to judge
    expanded = job.client.get_metric_history(rid, "execute/scenario/nodes_expanded")
    per_depth = job.client.get_metric_history(rid, "execute/all/nodes_expanded_per_depth")
    depths = sorted(m.step for m in per_depth)
    assert depths == list(range(len(depths))) and 1 <= len(depths) <= 4  # debug=tiny: planner.max_depth=3
    assert sum(m.value for m in per_depth) == sum(m.value for m in expanded)


def _fresh_process_predictions(uri: str, refs: list[str], entities: Path, out: Path) -> None:
    code = textwrap.dedent(f"""
        import mlflow, numpy as np
        from affexp.learning.mlflow_flavor import entities_frame, entities_from
        E = np.load({str(entities)!r})
        arrays = {{}}
        for i, ref in enumerate({refs!r}):
            model = mlflow.pyfunc.load_model(ref)
            layout = model.get_raw_model().layout
            pred = model.predict(entities_frame(layout, E))
            for action, rows in pred.groupby("action", sort=False):
                rows = rows.sort_values("entity")
                arrays[f"{{i}}/{{action}}/effect_id"] = rows["effect_id"].to_numpy()
                arrays[f"{{i}}/{{action}}/next"] = entities_from(layout, rows)
        np.savez({str(out)!r}, **arrays)
    """)
    env = {**os.environ, "MLFLOW_TRACKING_URI": uri}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]


def test_a_fresh_process_loads_the_registered_model_and_predicts_as_the_planner(job, tmp_path):
    entities = np.asarray(job.dataset.entities[:6], dtype=np.float64)
    np.save(tmp_path / "E.npy", entities)
    refs = [REGISTERED, f"runs:/{job.run.info.run_id}/model"]
    _fresh_process_predictions(job.uri, refs, tmp_path / "E.npy", tmp_path / "pred.npz")
    got = np.load(tmp_path / "pred.npz")
    planner_model = load_model_ref(REGISTERED, {"tracking": {"uri": job.uri}})  # what inputs.model= loads
    assert planner_model.hash == job.run.data.tags["learn.model_hash"]
    expected = planner_model.predict(entities)
    for i in range(len(refs)):
        for action, p in expected.items():
            np.testing.assert_array_equal(got[f"{i}/{action}/effect_id"], p.effect_id)
            np.testing.assert_array_equal(got[f"{i}/{action}/next"], p.next_entity)


def _plans(results: Path) -> list[tuple[str, list[str]]]:
    return [(r["name"], r["plan"]) for r in map(json.loads, results.read_text().splitlines())]


def test_planning_from_the_registered_model_gives_the_same_plans(job):
    out = _affexp(["debug=tiny", "stages=[plan]", f"inputs.model={REGISTERED}"], job.cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    first = Path(job.run.data.tags["output_dir"]) / "results.jsonl"
    again = Path(re.search(r"^results: (\S+)$", out.stdout, re.M).group(1))
    # the plan stage makes no look (a look is an action run in the simulator): a plan the
    # execute run found only after looking around is no plan there
    looked = {r["name"] for r in map(json.loads, first.read_text().splitlines()) if r.get("looks")}
    assert _plans(again) == [(name, [] if name in looked else plan) for name, plan in _plans(first)]
    assert any(plan for name, plan in _plans(first) if name not in looked)


def test_a_cached_rerun_logs_the_same_metric_names_and_registering_refits_nothing(job):
    # Without tracking.register_model the learn stage's cache key is the same: nothing is refitted.
    out = _affexp(["debug=tiny"], job.cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    again = job.client.get_run(_run_id(out.stdout))
    assert again.data.tags["learn.cached"] == "true" and again.data.tags["learn.model_hash"] == job.run.data.tags[
        "learn.model_hash"]
    assert set(again.data.metrics) == set(job.run.data.metrics)
    assert math.isnan(again.data.metrics["collect/instances_per_s"])  # nothing was collected this time
    assert math.isnan(again.data.metrics["learn/seconds/total"])
    assert [str(v.version) for v in job.client.search_model_versions("name = 'affexp-affordances'")] == ["1"]
    # The closing hint: the command that serves this store, and the run's page.
    exp, rid = again.info.experiment_id, again.info.run_id
    assert f"mlflow ui --backend-store-uri {job.uri} --host 127.0.0.1 --port 5000" in out.stdout
    assert f"http://127.0.0.1:5000/#/experiments/{exp}/runs/{rid}" in out.stdout
    assert not (job.cwd / "mlflow.db").exists() and not (job.cwd / "mlruns").exists()  # MLflow's cwd defaults unused
