"""The affexp command is Hydra's own: documented Hydra features work through the real CLI, and
what fails says so on one line (issue 15's failing commands, each now working or a one-line error)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mlflow.tracking import MlflowClient

AFFEXP = Path(sys.executable).with_name("affexp")
QUICK = ["debug=kinematic", "stages=[collect]", "collect.settings=2", "recording.enabled=false"]


def _affexp(args: list[str], cwd: Path, exe: list[str] | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "AFFEXP_CACHE": str(cwd / "cache")}
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.run([*(exe or [str(AFFEXP)]), *args], cwd=cwd, capture_output=True, text=True, env=env,
                          timeout=900)


def _runs(cwd: Path):
    client = MlflowClient(f"sqlite:///{cwd / 'runs' / 'mlflow.db'}")
    return client.search_runs([client.get_experiment_by_name("affexp").experiment_id])


def _sweep(cwd: Path):
    """(parent, children) of the one sweep in ``cwd``'s MLflow store."""
    runs = _runs(cwd)
    parents = [r for r in runs if r.data.tags.get("sweep") == "parent"]
    assert len(parents) == 1
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert len(children) == len(runs) - 1  # every other run is a child of that parent
    return parents[0], children


def _one_line_error(out: subprocess.CompletedProcess, *needles: str) -> str:
    assert out.returncode == 2, out.stdout[-2000:] + out.stderr[-2000:]
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("affexp: error: "), out.stderr[-3000:]
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def experiment_dir(tmp_path) -> Path:
    d = tmp_path / "myconf"
    (d / "experiment").mkdir(parents=True)
    (d / "experiment" / "mine.yaml").write_text("# @package _global_\nseed: 7\nlearn:\n  holdout: 0.3\n")
    return d


@pytest.mark.parametrize("how", ["-cd", "--config-dir", "hydra.searchpath"])
def test_an_experiment_from_a_users_config_folder_runs(tmp_path, experiment_dir, how):
    args = ([how, str(experiment_dir)] if how.startswith("-") else [f"hydra.searchpath=[file://{experiment_dir}]"])
    out = _affexp([*args, *QUICK[:2], "recording.enabled=false", "experiment=mine"], tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    (run,) = _runs(tmp_path)
    assert run.data.params["seed"] == "7" and run.data.params["learn.holdout"] == "0.3"


def test_glob_and_range_sweeps_run_one_child_per_value_under_one_parent(tmp_path):
    out = _affexp(["-m", "clusterer=glob(*kmeans)", "seed=range(0,2)", "debug=kinematic", "stages=[collect,learn]",
                   "collect.settings=4", "recording.enabled=false"], tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    parent, children = _sweep(tmp_path)
    assert parent.info.status == "FINISHED"
    combos = {(c.data.params["clusterer.name"], c.data.params["seed"]) for c in children}
    assert combos == {(k, s) for k in ("kmeans", "sklearn_kmeans") for s in ("0", "1")}
    # Each job's printed output is headed by its number and overrides.
    for num in range(4):
        assert f"== job {num}: clusterer=" in out.stdout
    assert out.stdout.count("learned affordances") == 4


def test_a_sweep_with_an_unknown_value_is_one_line_and_starts_nothing(tmp_path):
    out = _affexp(["-m", "clusterer=kmeans,kmeens", *QUICK], tmp_path)
    _one_line_error(out, "unknown clusterer 'kmeens'", "kmeans")
    assert not (tmp_path / "cache").exists()
    assert not (tmp_path / "runs" / "mlflow.db").exists()  # no parent run was created


def test_the_basic_sweeper_refuses_interval_in_one_line(tmp_path):
    out = _affexp(["-m", "clusterer.n_clusters=interval(2,4)", *QUICK], tmp_path)
    _one_line_error(out, "INTERVAL", "hydra/sweeper=optuna")


def test_tune_with_optuna_trials_are_children_of_one_parent_and_the_best_is_their_best(tmp_path):
    out = _affexp(["-m", "experiment=tune", "debug=kinematic", "hydra.sweeper.n_trials=3", "recording.enabled=false"],
                  tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    parent, children = _sweep(tmp_path)
    assert parent.info.status == "FINISHED" and len(children) == 3
    assert all(c.info.status == "FINISHED" for c in children)
    searched = {"clusterer.name", "clusterer.n_clusters", "learn.prototype", "classifier.name"}
    assert all(searched <= set(c.data.params) for c in children)
    assert len({tuple(c.data.params[k] for k in sorted(searched)) for c in children}) > 1  # it searched
    (result,) = tmp_path.glob("runs/multirun/*/*/optimization_results.yaml")
    best = yaml.safe_load(result.read_text())
    values = [c.data.metrics["execute/all/goal_reached_rate"] for c in children]
    assert best["best_value"] == pytest.approx(max(values))  # the task function returned the metric
    assert set(best["best_params"]) == {"clusterer", "clusterer.n_clusters", "learn.prototype", "classifier"}


def test_optuna_takes_interval_and_choice_overrides_from_the_command_line(tmp_path):
    out = _affexp(["-m", "hydra/sweeper=optuna", "hydra.sweeper.n_trials=2", "+objective=plan/all/plan_found_rate",
                   "hydra.sweeper.direction=maximize", "clusterer.n_clusters=int(interval(2,4))",
                   "classifier=choice(svm,knn)", "debug=kinematic", "stages=[collect,learn,plan]",
                   "recording.enabled=false"], tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    _, children = _sweep(tmp_path)
    assert len(children) == 2
    assert all(2 <= int(c.data.params["clusterer.n_clusters"]) <= 4 for c in children)


def test_a_tune_objective_the_job_does_not_produce_fails_the_sweep_in_one_line(tmp_path):
    out = _affexp(["-m", "experiment=tune", "hydra.sweeper.n_trials=1", "objective=learn/nothing", *QUICK], tmp_path)
    assert out.returncode != 0
    errors = [ln for ln in out.stderr.splitlines() if ln.startswith("affexp: error: ")]
    assert errors and all("objective 'learn/nothing' is not a metric" in e for e in errors), out.stderr[-2000:]
    assert "Traceback" not in out.stderr


def test_a_job_is_called_affexp_and_its_log_file_holds_what_it_printed(tmp_path):
    out = _affexp(["debug=kinematic", "stages=[collect,learn]", "collect.settings=4", "recording.enabled=false"],
                  tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    (log,) = tmp_path.glob("runs/20*/*/affexp.log")
    text = log.read_text()
    assert "learned affordances" in out.stdout and "learned affordances" in text
    assert "MLflow run" in text
    # Progress off a terminal: plain lines, one per learned action, on stderr and in the log.
    # (method=affexp's three sequence behaviours are learned after the five actions)
    actions = ["move-forward", "turn-left", "turn-right", "lift", "drop", "move-forward+move-forward",
               "turn-left+move-forward", "turn-right+move-forward"]
    for i, action in enumerate(actions, start=1):
        assert f"learn: {i}/8 actions  {action}:" in out.stderr and f"learn: {i}/8 actions  {action}:" in text
    assert "\r" not in out.stderr  # no progress bar redraws in a log
    help_text = _affexp(["--help"], tmp_path).stdout
    assert "affexp is powered by Hydra" in help_text and "app is powered" not in help_text


def test_python_dash_m_affexp_is_the_same_command(tmp_path):
    out = _affexp(["clusterer=agglomerative", "--cfg", "job"], tmp_path, exe=[sys.executable, "-m", "affexp"])
    assert out.returncode == 0, out.stderr
    assert yaml.safe_load(out.stdout)["clusterer"]["name"] == "agglomerative"
    bad = _affexp(["clusterer=kmeens"], tmp_path, exe=[sys.executable, "-m", "affexp"])
    _one_line_error(bad, "unknown clusterer 'kmeens'")


@pytest.fixture(scope="module")
def python_without_dart(tmp_path_factory) -> Path:
    """An environment like a plain ``pip install affexp``: everything of this one but the DART plugin."""
    venv = tmp_path_factory.mktemp("nodart") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    site = next(venv.glob("lib/python*/site-packages"))
    import sysconfig

    for entry in Path(sysconfig.get_paths()["purelib"]).iterdir():
        if not entry.name.startswith(("affexp_dart", "__editable__.affexp_dart", "__editable___affexp_dart")):
            (site / entry.name).symlink_to(entry)
    return venv / "bin" / "python"


@pytest.mark.parametrize("args", [["stages=[collect]"], ["--info", "searchpath"]])
def test_without_the_dart_plugin_the_default_names_the_install_command(tmp_path, python_without_dart, args):
    out = _affexp(args, tmp_path, exe=[str(python_without_dart), "-m", "affexp"])
    _one_line_error(out, "unknown simulator 'dart'", "kinematic", "pip install 'affexp[dart]'")
    ok = _affexp(["simulator=kinematic", *QUICK[1:]], tmp_path, exe=[str(python_without_dart), "-m", "affexp"])
    assert ok.returncode == 0, ok.stderr[-2000:]
