"""Sweep definitions, run names and the parent's metrics per k, without running a sweep."""

from types import SimpleNamespace

from affexp.sweeps import job_run_name, metrics_by_step, sweep_definition, swept_values


def test_the_definition_is_every_override_and_sweeper_param_with_the_swept_keys():
    params, swept = sweep_definition(["debug=kinematic", "clusterer.n_clusters=2,3", "+simulator.extra=1",
                                      "hydra/launcher=joblib"], {"classifier": "svm,knn", "seed": "0"})
    assert params == {"classifier": "svm,knn", "seed": "0", "debug": "kinematic", "clusterer.n_clusters": "2,3",
                      "simulator.extra": "1", "hydra/launcher": "joblib"}
    assert swept == ["classifier", "clusterer.n_clusters"]
    params, swept = sweep_definition(["clusterer.n_clusters=range(5,20,5)"])
    assert params == {"clusterer.n_clusters": "range(5,20,5)"} and swept == ["clusterer.n_clusters"]


def test_an_experiment_files_sweeper_params_are_part_of_the_definition():
    from hydra import compose, initialize_config_module

    with initialize_config_module("affexp.conf", version_base="1.3"):
        cfg = compose("config", overrides=["experiment=sweep_example"], return_hydra_config=True)
    sweeper = {str(k): str(v) for k, v in cfg.hydra.sweeper.params.items()}   # what the sweep callback reads
    params, swept = sweep_definition(["experiment=sweep_example"], sweeper)
    assert params == {"clusterer.n_clusters": "10,20,30", "classifier": "svm,random_forest",
                      "experiment": "sweep_example"}
    assert swept == ["clusterer.n_clusters", "classifier"]


def test_jobs_are_named_by_their_swept_overrides():
    job = ["debug=kinematic", "clusterer.n_clusters=10", "classifier=svm"]
    assert job_run_name(job, ["clusterer.n_clusters", "classifier"]) == "clusterer.n_clusters=10 classifier=svm"
    assert job_run_name(job) == "debug=kinematic clusterer.n_clusters=10 classifier=svm"
    assert job_run_name([]) == "defaults"
    assert swept_values(job, ["classifier"]) == {"classifier": "svm"}


def _child(values, metrics):
    import json

    return SimpleNamespace(data=SimpleNamespace(tags={"affexp.sweep_values": json.dumps(values)}, metrics=metrics))


def test_the_parent_plots_each_metric_against_the_integer_key():
    children = [_child({"clusterer.n_clusters": k, "classifier": c}, {"learn/accuracy/lift": int(k) / 10 + (c == "svm")})
                for k in ("5", "10") for c in ("svm", "knn")]
    key, series = metrics_by_step(["clusterer.n_clusters", "classifier"], children)
    assert key == "clusterer.n_clusters"
    assert series == {"svm/learn/accuracy/lift": {5: 1.5, 10: 2.0}, "knn/learn/accuracy/lift": {5: 0.5, 10: 1.0}}
    # No integer key (or two of them): no steps.
    assert metrics_by_step(["classifier"], children) == (None, {})
