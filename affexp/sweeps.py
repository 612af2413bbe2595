"""Hydra multirun sweeps as one MLflow parent run with a child run per job.

:class:`MlflowSweepCallback` is a Hydra ``Callback`` (configured in ``conf/config.yaml``
under ``hydra.callbacks``). ``on_multirun_start`` creates the experiment and the parent
run *before* the sweeper launches any job, so parallel jobs never race to create them on
the SQLite store; the parent is tagged with the sweep directory, and every job - in this
process, a joblib worker, a SLURM node - finds its parent through that tag
(:func:`find_parent`). ``on_multirun_end`` ends the parent FINISHED if every child
finished and FAILED otherwise (the command then exits with status 1). Any sweeper works:
the basic one, ``hydra/sweeper=optuna`` (``experiment=tune``), Ax, Nevergrad.
"""

from __future__ import annotations

import atexit
import sys
from datetime import datetime
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from affexp.errors import AffexpError
from affexp.tracking import Tracker, default_tracking_uri

#: Tag naming the sweep directory on the parent run; jobs find their parent by it.
SWEEP_DIR_TAG = "affexp.sweep_dir"
_BASIC_SWEEPER = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"


def _uri(tracking: Any) -> str:
    return tracking.get("uri") or default_tracking_uri()


class MlflowSweepCallback(Callback):
    """The sweep's parent MLflow run, from the start of a multirun to its end."""

    def __init__(self) -> None:
        self.parent: Tracker | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        if not _jobs_compose(config):
            return  # the sweeper reports the bad value itself, before any job runs
        overrides = [str(o) for o in config.hydra.overrides.task]
        name = "sweep-" + datetime.now().strftime("%Y-%m-%d-%H-%M-%S")
        try:
            self.parent = Tracker.start(_uri(config.tracking), config.tracking.get("experiment", "affexp"),
                                        run_name=name, tags={"sweep": "parent", "overrides": " ".join(overrides),
                                                             SWEEP_DIR_TAG: str(config.hydra.sweep.dir)})
        except AffexpError as exc:
            # Hydra turns a callback's exceptions into warnings; a sweep without its parent
            # run must not start, so stop here with the one-line error.
            print(f"affexp: error: {exc}", file=sys.stderr)
            raise SystemExit(2) from None
        atexit.register(self._abandon)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self.parent is None:
            return
        atexit.unregister(self._abandon)
        status, failed, total = finish_parent(self.parent)
        self.parent = None
        if status != "FINISHED":
            print(f"affexp: error: {failed} of {total} sweep jobs failed (see above); the sweep's parent run "
                  f"is FAILED", file=sys.stderr)
            raise SystemExit(1)  # a callback's exceptions become warnings; the exit status must say it

    def _abandon(self) -> None:
        """A sweep that stopped with an exception never reaches ``on_multirun_end``."""
        if self.parent is not None:
            self.parent.set_tags({"sweep.aborted": "true"})
            self.parent.end("FAILED")
            self.parent = None


def _jobs_compose(config: DictConfig) -> bool:
    """For Hydra's basic sweeper: does every job's config compose? (The same check the
    sweeper makes before launching, made before the parent run exists.) Other sweepers
    choose their values as they go, so there is nothing to check in advance."""
    if config.hydra.sweeper.get("_target_") != _BASIC_SWEEPER:
        return True
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    loader = GlobalHydra.instance().config_loader()
    params = config.hydra.sweeper.get("params") or {}
    lines = [f"{k}={v}" for k, v in params.items()] + [str(o) for o in config.hydra.overrides.task]
    try:
        parsed = OverridesParser.create(config_loader=loader).parse_overrides(lines)
        for batch in BasicSweeper.split_arguments(parsed, None):
            for job in batch:
                loader.load_sweep_config(config, list(job))
    except Exception:  # noqa: BLE001 - reported by the sweeper, on one line by affexp.cli
        return False
    return True


def find_parent(tracking: Any, sweep_dir: str) -> str | None:
    """The id of the running parent run of the sweep writing to ``sweep_dir``, if any."""
    from mlflow.tracking import MlflowClient

    from affexp.tracking import _retry

    client = MlflowClient(tracking_uri=_uri(tracking))
    exp = client.get_experiment_by_name(tracking.get("experiment", "affexp"))
    if exp is None:
        return None
    runs = _retry(lambda: client.search_runs(
        [exp.experiment_id], filter_string=f"tags.`{SWEEP_DIR_TAG}` = '{sweep_dir}' and attributes.status = 'RUNNING'",
        order_by=["attributes.start_time DESC"], max_results=1))
    return runs[0].info.run_id if runs else None


def finish_parent(parent: Tracker) -> tuple[str, int, int]:
    """End the parent run; FAILED if any child did not finish. Returns (status, failed, children)."""
    if not parent.enabled:
        return "FINISHED", 0, 0
    children = parent.client.search_runs(
        [parent.client.get_run(parent.run_id).info.experiment_id],
        filter_string=f"tags.mlflow.parentRunId = '{parent.run_id}'",
    )
    failed = sum(c.info.status != "FINISHED" for c in children)
    status = "FINISHED" if children and not failed else "FAILED"
    parent.log_metrics({"children": len(children), "children_failed": failed}, prefix="sweep/")
    parent.end(status)
    return status, failed, len(children)
