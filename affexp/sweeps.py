"""Hydra multirun sweeps as one MLflow parent run with a child run per job.

:class:`MlflowSweepCallback` is a Hydra ``Callback`` (``hydra/callbacks: mlflow_sweep`` in
``conf/config.yaml``, its node in ``hydra_plugins/affexp_searchpath/sweep_callback.py``).
``on_multirun_start`` creates the experiment and the parent run *before* the sweeper
launches any job, so parallel jobs never race to create them on the SQLite store; the
parent is tagged with the sweep directory, and every job - in this process, a joblib
worker, a SLURM node - finds its parent through that tag (:func:`find_parent`). Any
sweeper works: the basic one, ``hydra/sweeper=optuna``
(``experiment=tune``), Ax, Nevergrad.

* The parent is named ``sweep <the swept overrides>`` and carries the sweep definition as
  params: one per override or ``hydra.sweeper.params`` entry (``clusterer.n_clusters`` =
  ``10,20,30``), the same names as the children's flattened config where they coincide.
* A child is named by its swept overrides (``clusterer.n_clusters=10 classifier=svm``) and
  tagged with their values (``affexp.sweep_values``); it reads the swept keys from its
  parent's ``sweep.keys`` tag.
* ``on_multirun_end`` ends the parent FINISHED if every child finished and FAILED otherwise
  (the command then exits with status 1); if exactly one swept key has integer values (``k``
  in ``clusterer.n_clusters=5,10,20``) the parent also gets every finished child's metrics
  *as steps* ``k``, so its charts plot each metric against ``k`` (prefixed by the other
  swept values, ``svm/learn/...``, if any).
"""

from __future__ import annotations

import atexit
import contextlib
import json
import re
import sys
from collections.abc import Mapping, Sequence
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from affexp.errors import AffexpError
from affexp.tracking import Tracker, default_tracking_uri, source_tags

#: Tag naming the sweep directory on the parent run; jobs find their parent by it.
SWEEP_DIR_TAG = "affexp.sweep_dir"
_BASIC_SWEEPER = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"
_MAX_NAME = 200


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
        # The user's own ``hydra/...`` choices (launcher, its workers) belong to the sweep's
        # definition too; ``hydra.mode`` is Hydra's own note that this is a multirun.
        launcher = [str(o) for o in config.hydra.overrides.hydra if not str(o).startswith("hydra.mode=")]
        node = config.hydra.sweeper.get("params")
        sweeper_params = OmegaConf.to_container(node, resolve=False) if node is not None else {}
        try:
            self.parent = start_parent(config.tracking, overrides, {str(k): str(v) for k, v in sweeper_params.items()},
                                       sweep_dir=str(config.hydra.sweep.dir), hydra_overrides=launcher)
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
            with contextlib.suppress(Exception):  # at exit: the store may be gone already
                _end_orphans(self.parent, _children(self.parent, self.parent.experiment_id))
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


def find_parent(tracking: Any, sweep_dir: str) -> tuple[str, list[str]] | None:
    """``(run id, swept keys)`` of the running parent run of the sweep writing to ``sweep_dir``, if any."""
    from mlflow.tracking import MlflowClient

    from affexp.tracking import retry_locked, store_setup_lock

    uri = _uri(tracking)
    with store_setup_lock(uri):  # the first use of a new SQLite store creates its tables
        client = MlflowClient(tracking_uri=uri)
        exp = client.get_experiment_by_name(tracking.get("experiment", "affexp"))
    if exp is None:
        return None
    runs = retry_locked(lambda: client.search_runs(
        [exp.experiment_id], filter_string=f"tags.`{SWEEP_DIR_TAG}` = '{sweep_dir}' and attributes.status = 'RUNNING'",
        order_by=["attributes.start_time DESC"], max_results=1))
    if not runs:
        return None
    return runs[0].info.run_id, list(json.loads(runs[0].data.tags.get("sweep.keys", "[]")))


def start_parent(tracking: Any, overrides: list[str], sweeper_params: Mapping[str, Any] | None = None,
                 sweep_dir: str | None = None, hydra_overrides: Sequence[str] = ()) -> Tracker:
    """Create the sweep's parent run: named by the swept overrides, the sweep definition (with the
    user's ``hydra/...`` overrides such as the launcher) as params."""
    params, swept = sweep_definition([*overrides, *hydra_overrides], sweeper_params)
    shown = [f"{k}={v}" for k, v in params.items() if k in {_param_key(s) for s in swept}]
    name = "sweep " + (" ".join(shown) or " ".join(overrides))
    tags = {**source_tags(), "sweep": "parent", "overrides": " ".join(overrides), "sweep.keys": json.dumps(swept)}
    if sweep_dir is not None:
        tags[SWEEP_DIR_TAG] = sweep_dir
    parent = Tracker.start(_uri(tracking), tracking.get("experiment", "affexp"),
                           run_name=name if len(name) <= _MAX_NAME else name[: _MAX_NAME - 3] + "...", tags=tags)
    parent.log_params(params)
    return parent


def finish_parent(parent: Tracker) -> tuple[str, int, int]:
    """End the parent run; FAILED if any child did not finish. Returns (status, failed, children)."""
    if not parent.enabled:
        return "FINISHED", 0, 0
    run = parent.client.get_run(parent.run_id)
    children = _children(parent, run.info.experiment_id)
    _end_orphans(parent, children)
    failed = sum(c.info.status != "FINISHED" for c in children)
    status = "FINISHED" if children and not failed else "FAILED"
    parent.log_metrics({"children": len(children), "children_failed": failed}, prefix="sweep/")
    swept = json.loads(run.data.tags.get("sweep.keys", "[]"))
    step_key, series = metrics_by_step(swept, [c for c in children if c.info.status == "FINISHED"])
    if step_key:
        parent.log_steps(series)
        parent.set_tags({"sweep.step": step_key})
    parent.end(status)
    return status, failed, len(children)


def _children(parent: Tracker, experiment_id: str) -> list[Any]:
    return parent.client.search_runs(
        [experiment_id], filter_string=f"tags.mlflow.parentRunId = '{parent.run_id}'", max_results=50000)


def _end_orphans(parent: Tracker, children: Sequence[Any]) -> None:
    """Children still RUNNING when the sweep ends lost their job with its process (a killed
    worker, a lost cluster node): end them KILLED, so the UI does not show them running."""
    from affexp.tracking import retry_locked

    for child in children:
        if child.info.status == "RUNNING":  # counted as failed by the caller, whatever it ends as
            retry_locked(lambda run_id=child.info.run_id: parent.client.set_terminated(run_id, "KILLED"))


def _parse(overrides: Sequence[str]) -> list[Any]:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides([o for o in overrides if not o.startswith("-")])


def _key(override: Any) -> str:
    key = override.key_or_group
    return f"{key}@{override.package}" if override.package else key


def _param_key(key: str) -> str:
    """An override key as an MLflow param name (which allows letters, digits, ``_-./`` and spaces)."""
    return re.sub(r"[^\w\-./ ]", "_", key)


def sweep_definition(overrides: Sequence[str], sweeper_params: Mapping[str, Any] | None = None
                     ) -> tuple[dict[str, str], list[str]]:
    """``(params, swept keys)`` of a sweep from its command-line overrides and
    ``hydra.sweeper.params``: a param per key (its value as written), and the keys that vary."""
    params: dict[str, str] = {}
    swept: list[str] = []
    lines = [f"{k}={v}" for k, v in (sweeper_params or {}).items()] + list(overrides)
    for o in _parse(lines):
        key = _key(o)
        params[_param_key(key)] = o.input_line.split("=", 1)[1] if "=" in o.input_line else "(deleted)"
        if o.is_sweep_override() and key not in swept:
            swept.append(key)
    return params, swept


# ------------------------------------------------------------------ naming
def job_run_name(overrides: Sequence[str], swept: Sequence[str] | None = None) -> str:
    """A job's run name: its swept overrides in a sweep, else all its overrides (or ``defaults``)."""
    chosen = list(overrides)
    if swept:
        keys = set(swept)
        chosen = [o.input_line for o in _parse(overrides) if _key(o) in keys] or chosen
    name = " ".join(chosen) or "defaults"
    return name if len(name) <= _MAX_NAME else name[: _MAX_NAME - 3] + "..."


def swept_values(overrides: Sequence[str], swept: Sequence[str]) -> dict[str, str]:
    """``{swept key: this job's value}``."""
    keys = set(swept)
    return {_key(o): o.input_line.split("=", 1)[1] for o in _parse(overrides) if _key(o) in keys and "=" in o.input_line}


def metrics_by_step(swept: Sequence[str], children: Sequence[Any]) -> tuple[str | None, dict[str, dict[int, float]]]:
    """``(k, {metric: {k value: child's value}})`` when exactly one swept key ``k`` has integer values."""
    values = [json.loads(c.data.tags.get("affexp.sweep_values", "{}")) for c in children]

    def integral(key: str) -> bool:
        return bool(values) and all(re.fullmatch(r"-?\d+", str(v.get(key, ""))) for v in values)

    ints = [k for k in swept if integral(k)]
    if len(ints) != 1:
        return None, {}
    k, others = ints[0], [s for s in swept if s != ints[0]]
    series: dict[str, dict[int, float]] = {}
    for child, v in zip(children, values):
        group = "-".join(re.sub(r"[^\w\-.]", "_", str(v.get(o, ""))) for o in others)
        for name, value in child.data.metrics.items():
            if not name.startswith("sweep/"):
                series.setdefault(f"{group}/{name}" if group else name, {})[int(v[k])] = value
    return k, series
