"""Tracker details: absent values as NaN, steps, the closing hint per kind of tracking URI."""

import math

from mlflow.tracking import MlflowClient

from affexp.tracking import Tracker, ui_hint


def test_absent_values_are_nan_and_steps_are_kept(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    t = Tracker.start(uri, "t")
    t.log_metrics({"a": 1, "b": None, "c": float("inf"), "d": "text", "e": True,
                   "accuracy": {"turn-left+move-forward": 0.5}}, prefix="s/")
    t.log_steps({"seq": {0: 1.0, 1: None, 2: 3.0}}, prefix="s/")
    t.end()
    client = MlflowClient(uri)
    m = client.get_run(t.run_id).data.metrics
    assert set(m) == {"s/a", "s/b", "s/c", "s/seq", "s/accuracy.turn-left_then_move-forward"}
    assert m["s/a"] == 1 and math.isnan(m["s/b"]) and math.isnan(m["s/c"])
    hist = sorted((x.step, x.value) for x in client.get_metric_history(t.run_id, "s/seq"))
    assert [s for s, _ in hist] == [0, 1, 2] and math.isnan(hist[1][1]) and hist[2][1] == 3.0


def test_the_closing_hint_fits_every_kind_of_tracking_uri(tmp_path):
    rid, exp = "a" * 32, "3"
    page = f"#/experiments/{exp}/runs/{rid}"
    sqlite = ui_hint("sqlite:////x/runs/mlflow.db", exp, rid)
    assert "mlflow ui --backend-store-uri sqlite:////x/runs/mlflow.db --host 127.0.0.1 --port 5000" in sqlite
    assert f"http://127.0.0.1:5000/{page}" in sqlite
    server = ui_hint("http://127.0.0.1:5000", exp, rid)
    assert server == f"MLflow run {rid}: http://127.0.0.1:5000/{page}" and "mlflow ui" not in server
    assert ui_hint("https://mlflow.example.org/", exp, rid).endswith(f"https://mlflow.example.org/{page}")
    folder = ui_hint(str(tmp_path / "mlruns"), exp, rid)
    assert f"--backend-store-uri {(tmp_path / 'mlruns').as_uri()} " in folder
    assert f"--backend-store-uri file:///y/mlruns " in ui_hint("file:///y/mlruns", exp, rid)
    db = ui_hint("postgresql://me:secret@db.example.org:5432/mlflow", exp, rid)
    assert "secret" not in db and "postgresql://me:***@db.example.org:5432/mlflow" in db
    assert "mlflow ui" not in ui_hint("databricks", exp, rid)


def _log_same_dataset(uri, barrier, results):
    tracker = Tracker.start(uri, "race")
    barrier.wait()
    try:
        tracker.log_dataset("relation-instances", "abc123", instances=10, source={"seed": 0})
        results.put("ok")
    except Exception as exc:  # noqa: BLE001 - reported to the test
        results.put(f"{type(exc).__name__}: {exc}"[:200])


def test_parallel_jobs_can_log_the_same_dataset(tmp_path):
    # Sweep jobs sharing one dataset log it at the same moment: MLflow's get-or-create of the
    # dataset row races (UNIQUE constraint failed) unless the loser tries again.
    import multiprocessing as mp

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    Tracker.start(uri, "race").end()
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(4), ctx.Queue()
    procs = [ctx.Process(target=_log_same_dataset, args=(uri, barrier, results)) for _ in range(4)]
    for p in procs:
        p.start()
    outcomes = [results.get(timeout=300) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    assert outcomes == ["ok"] * 4
    runs = MlflowClient(uri).search_runs([MlflowClient(uri).get_experiment_by_name("race").experiment_id])
    assert sum(len(r.inputs.dataset_inputs) for r in runs) == 4
