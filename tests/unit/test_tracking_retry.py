"""Parallel jobs share one SQLite MLflow store: a write that finds the database locked by
another process is retried (tenacity) instead of failing the job; other errors are not."""

from __future__ import annotations

import sqlite3
import threading
import time

import pytest
from mlflow.exceptions import MlflowException

from affexp.tracking import Tracker, retry_locked


def test_a_write_waits_out_another_writers_lock(tmp_path):
    db = tmp_path / "mlflow.db"
    tracker = Tracker.start(f"sqlite:///{db}", "retry", run_name="r")
    holder = sqlite3.connect(db, isolation_level=None, check_same_thread=False)
    holder.execute("BEGIN EXCLUSIVE")  # another job in the middle of a write
    # Held past SQLite's 5 s busy timeout, so MLflow's first attempt fails "database is locked".
    release = threading.Timer(6.5, lambda: holder.execute("COMMIT"))
    release.start()
    t = time.perf_counter()
    try:
        tracker.log_metrics({"x": 1.0}, prefix="test/")
    finally:
        release.join()
        holder.close()
    assert time.perf_counter() - t > 6.0  # it did wait for the lock
    run = tracker.client.get_run(tracker.run_id)
    assert run.data.metrics == {"test/x": 1.0}


def test_other_errors_are_not_retried():
    calls = []

    def bad() -> None:
        calls.append(1)
        raise MlflowException("no such run", error_code="RESOURCE_DOES_NOT_EXIST")

    with pytest.raises(MlflowException, match="no such run"):
        retry_locked(bad)
    assert calls == [1]
