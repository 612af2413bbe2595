"""The Hydra app: a thin ``@hydra.main`` around :func:`run`, which tests call directly.

One job = one MLflow run (resolved config as flattened params, ``.hydra/`` as an artifact)
and one rerun recording (``recording.rrd`` in the job's output directory, attached to the
run). The run is named by its overrides (``clusterer.n_clusters=10``; in a sweep, by the
swept ones) and carries MLflow's standard source tags (``mlflow.source.git.commit``, ...)
and the overrides as a tag. A job that fails ends its run as FAILED, one stopped by SIGINT
or SIGTERM as KILLED (one killed by ``kill -9`` is marked KILLED by the next job on the
host); a single job stopped by a config error that only a stage could find leaves its run
in MLflow's trash (a bad config found before the start leaves no run at all).
"""

from __future__ import annotations

import json
import logging
import math
import sys
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig, OmegaConf

from affexp.errors import OUT_OF_MEMORY, AffexpError, ConfigError, Interrupted
from affexp.recording import Recorder
from affexp.run_dirs import register as _register_run_dirs
from affexp.tracking import Tracker, default_tracking_uri, source_tags

log = logging.getLogger("affexp")
_register_run_dirs()  # ${affexp.unique_dir:...} in hydra.run.dir and hydra.sweep.dir


def run(cfg: DictConfig, output_dir: str | Path, overrides: list[str] | None = None,
        parent_run_id: str | None = None, sweep_keys: list[str] | None = None) -> dict[str, Any]:
    """Run the configured stages; returns the metrics of every stage. In a sweep,
    ``parent_run_id`` is the sweep's parent run and ``sweep_keys`` the swept keys (the run is
    named by this job's values of them)."""
    from affexp.pipeline import run_stages, validate_config

    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    if parent_run_id is None:
        validate_config(cfg)  # a single job with a bad config starts no MLflow run at all
    from affexp.sweeps import job_run_name, swept_values

    uri = cfg.tracking.uri or default_tracking_uri()
    overrides = list(overrides or [])
    tags = {**source_tags(), "overrides": " ".join(overrides) or "(defaults)", "output_dir": str(output_dir)}
    for group in ("method", "simulator", "features", "clusterer", "classifier", "effect_predictor", "planner", "goal"):
        tags[group] = str(cfg[group].get("name", ""))
    keys = sweep_keys if parent_run_id else None
    if keys:
        tags["affexp.sweep_values"] = json.dumps(swept_values(overrides, keys))
    tracker = Tracker.start(uri, cfg.tracking.experiment, run_name=job_run_name(overrides, keys), tags=tags,
                            parent_run_id=parent_run_id)
    recorder = Recorder.disabled()
    status, config_error = "FAILED", None
    try:
        if parent_run_id is not None:
            validate_config(cfg)  # a sweep job with a bad value is a FAILED child run
        tracker.log_params(OmegaConf.to_container(cfg, resolve=True))
        hydra_dir = output_dir / ".hydra"
        if hydra_dir.is_dir():
            tracker.log_artifact(hydra_dir, "hydra")
        if cfg.recording.enabled:
            recorder = Recorder.to_file(output_dir / "recording.rrd", recording_id=tracker.run_id or output_dir.name)
        metrics = run_stages(cfg, output_dir, tracker=tracker, recorder=recorder)
        status = "FINISHED"
        return {"run_id": tracker.run_id, "experiment_id": tracker.experiment_id, "tracking_uri": uri,
                "output_dir": str(output_dir), **metrics}
    except (KeyboardInterrupt, Interrupted):
        status = "KILLED"
        raise
    except ConfigError as exc:
        # Found inside a stage (a value only the simulator or extractor can judge): a
        # single job's run is no real attempt and goes to MLflow's trash; a sweep child
        # stays FAILED, for its parent to count.
        config_error = str(exc) if parent_run_id is None else None
        raise
    finally:
        recorder.flush()
        if recorder.path is not None and recorder.path.exists():
            tracker.log_artifact(recorder.path, "rerun")
        if config_error is not None:
            tracker.discard(config_error)
        else:
            tracker.end(status)


@hydra.main(version_base="1.3", config_path="pkg://affexp.conf", config_name="config")
def hydra_entry(cfg: DictConfig) -> Any:
    """The task function. Returns the job's metrics, or - when the config names an
    ``objective`` metric (``experiment=tune``) - that metric alone, as sweepers such as
    Optuna expect; a sweep job that fails then raises, which the sweeper counts as a failed
    trial."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from affexp.pipeline import print_summary

    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    overrides = list(hc.overrides.task)
    header = f"job {hc.job.num}: {' '.join(overrides) or '(defaults)'}" if multirun else None
    if header:
        log.info(header)
    objective = cfg.get("objective")
    try:
        from affexp.sweeps import find_parent

        found = find_parent(cfg.tracking, str(hc.sweep.dir)) if multirun else None
        parent, keys = found if found else (None, None)
        result = run(cfg, hc.runtime.output_dir, overrides, parent_run_id=parent, sweep_keys=keys)
        value = _objective(result, objective) if objective else None
    except (AffexpError, MemoryError) as exc:
        if isinstance(exc, MemoryError):  # a budget no config value should get past; still one line
            exc = AffexpError(OUT_OF_MEMORY)
        log.error("affexp: error: %s", exc)
        if not multirun:
            sys.exit(2)
        if objective:
            raise  # a failed trial: the sweeper records it (and stops past its max_failure_rate)
        # The child run is already FAILED; the other jobs go on, and the sweep's parent run
        # (and the exit status) report the failure when the sweep ends.
        return {"error": str(exc)}
    print_summary(result, header=header)
    return value if objective else result


def _objective(result: dict[str, Any], name: str) -> float:
    """The metric a sweeper optimises, as a float; a missing or undefined one is an error."""
    from affexp.errors import ConfigError

    if name not in result:
        known = ", ".join(sorted(k for k in result if k.count("/") >= 2)) or "none: run the plan/execute stages"
        raise ConfigError(f"objective {name!r} is not a metric this job produces; it has {known}")
    value = float(result[name])
    if math.isnan(value):
        raise AffexpError(f"objective {name!r} is undefined (NaN) for this job: nothing to judge")
    return value
