"""Hydra multirun sweeps as one MLflow parent run with a child run per job.

``affexp -m ...`` creates the experiment and the parent run *before* Hydra launches any
job (so parallel jobs never race to create them on the SQLite store) and hands the
parent's id to every job through ``AFFEXP_PARENT_RUN_ID`` (inherited by the joblib
launcher's worker processes). When the sweep returns, the parent ends FINISHED if every
child finished and FAILED otherwise.
"""

from __future__ import annotations

import os
from datetime import datetime
from typing import Any

from affexp.tracking import Tracker, default_tracking_uri

PARENT_ENV = "AFFEXP_PARENT_RUN_ID"


def start_parent(tracking: Any, overrides: list[str]) -> Tracker:
    uri = tracking.get("uri") or default_tracking_uri()
    name = "sweep-" + datetime.now().strftime("%Y-%m-%d-%H-%M-%S")
    parent = Tracker.start(uri, tracking.get("experiment", "affexp"), run_name=name,
                           tags={"sweep": "parent", "overrides": " ".join(overrides)})
    os.environ[PARENT_ENV] = parent.run_id or ""
    return parent


def finish_parent(parent: Tracker) -> str:
    """End the parent run; FAILED if any child did not finish. Returns the status."""
    os.environ.pop(PARENT_ENV, None)
    if not parent.enabled:
        return "FINISHED"
    children = parent.client.search_runs(
        [parent.client.get_run(parent.run_id).info.experiment_id],
        filter_string=f"tags.mlflow.parentRunId = '{parent.run_id}'",
    )
    ok = children and all(c.info.status == "FINISHED" for c in children)
    status = "FINISHED" if ok else "FAILED"
    parent.log_metrics({"children": len(children),
                        "children_failed": sum(c.info.status != "FINISHED" for c in children)}, prefix="sweep/")
    parent.end(status)
    return status


def parent_run_id() -> str | None:
    return os.environ.get(PARENT_ENV) or None
