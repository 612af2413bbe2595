"""The launcher's work: join, submit one task per job, gather the results in job order."""

from __future__ import annotations

import io
import logging
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, JobStatus, configure_log, filter_overrides, run_job, setup_globals
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, ListConfig, OmegaConf, open_dict

from affexp.cluster import ClusterLost, import_ray, ray_session
from affexp.errors import ConfigError

log = logging.getLogger(__name__)

WHAT = "hydra/launcher=ray_cluster"
POLL_S = 1.0


def _plain(value: Any) -> Any:
    if isinstance(value, (DictConfig, ListConfig)):
        return OmegaConf.to_container(value, resolve=True)
    return value


class _Tee(io.TextIOBase):
    """A stream that writes to ``stream`` (the node's worker log) and keeps a copy."""

    def __init__(self, stream: Any) -> None:
        self.stream, self.copy = stream, io.StringIO()

    def write(self, text: str) -> int:
        self.copy.write(text)
        try:
            self.stream.write(text)
        except (OSError, ValueError):
            pass
        return len(text)

    def flush(self) -> None:
        try:
            self.stream.flush()
        except (OSError, ValueError):
            pass

    def isatty(self) -> bool:
        return False  # progress as plain lines, not a bar: the output is printed later


def run_job_on_node(hydra_context: HydraContext, sweep_config: DictConfig, task_function: TaskFunction,
                    singleton_state: dict[Any, Any]) -> tuple[JobReturn, str, str, str]:
    """The task: one Hydra job, with its printed output captured. Returns the job's result,
    its stdout and stderr, and the node it ran on."""
    import ray

    setup_globals()
    Singleton.set_state(singleton_state)
    HydraConfig.instance().set_config(sweep_config)
    old_cwd, old_out, old_err = os.getcwd(), sys.stdout, sys.stderr
    out, err = _Tee(old_out), _Tee(old_err)
    sys.stdout, sys.stderr = out, err
    try:
        cwd = Path(str(sweep_config.hydra.runtime.cwd))
        if cwd.is_dir():
            os.chdir(cwd)
        else:
            print(f"{WHAT}: {cwd} does not exist on this node; job {sweep_config.hydra.job.num} runs in "
                  f"{old_cwd}", file=sys.stderr)
        ret = run_job(hydra_context=hydra_context, task_function=task_function, config=sweep_config,
                      job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")
    finally:
        sys.stdout, sys.stderr = old_out, old_err
        os.chdir(old_cwd)
    return ret, out.copy.getvalue(), err.copy.getvalue(), ray.get_runtime_context().get_node_id()


def _lost(sweep_config: DictConfig, overrides: Sequence[str], exc: BaseException) -> JobReturn:
    """A job whose task did not come back: a failed job for the sweeper."""
    ret = JobReturn(overrides=list(overrides), cfg=sweep_config, hydra_cfg=sweep_config,
                    task_name=str(sweep_config.hydra.job.name))
    ret.status = JobStatus.FAILED
    ret.return_value = exc
    return ret


def _options(launcher: Any) -> dict[str, Any]:
    options: dict[str, Any] = {"num_cpus": launcher.num_cpus, "max_retries": 0, **_plain(launcher.remote)}
    env = {k: os.environ[k] for k in launcher.pass_env if k in os.environ}
    if env:
        runtime_env = dict(options.get("runtime_env") or {})
        runtime_env["env_vars"] = {**env, **dict(runtime_env.get("env_vars") or {})}
        options["runtime_env"] = runtime_env
    return options


def _check_fits(ray: Any, num_cpus: float) -> None:
    largest = max((n["Resources"].get("CPU", 0.0) for n in ray.nodes() if n["Alive"]), default=0.0)
    if num_cpus > largest:
        raise ConfigError(f"hydra.launcher.num_cpus={num_cpus:g} but the largest node of the Ray cluster has "
                          f"{largest:g} CPUs; no job could start (lower it, or add bigger nodes)")


def launch(launcher: Any, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
    setup_globals()
    assert launcher.config is not None and launcher.hydra_context is not None
    configure_log(launcher.config.hydra.hydra_logging, launcher.config.hydra.verbose)
    sweep_dir = Path(str(launcher.config.hydra.sweep.dir))
    sweep_dir.mkdir(parents=True, exist_ok=True)
    ray = import_ray(WHAT)
    address = launcher.address or os.environ.get("RAY_ADDRESS") or "auto"
    with ray_session(address, local_cpus=None, what=WHAT, init=_plain(launcher.init)) as watch:
        _check_fits(ray, launcher.num_cpus)
        task = ray.remote(run_job_on_node)
        options = _options(launcher)
        log.info("%s: %d jobs on the Ray cluster at %s, %g CPUs each; sweep output dir %s", WHAT, len(job_overrides),
                 watch.where, launcher.num_cpus, sweep_dir)
        state = Singleton.get_state()
        jobs: dict[Any, tuple[int, Sequence[str], DictConfig, float]] = {}
        for offset, overrides in enumerate(job_overrides):
            idx = initial_job_idx + offset
            log.info("\t#%d : %s", idx, " ".join(filter_overrides(overrides)))
            sweep_config = launcher.hydra_context.config_loader.load_sweep_config(launcher.config, list(overrides))
            with open_dict(sweep_config):
                sweep_config.hydra.job.id = f"{sweep_config.hydra.job.name}_{idx}"
                sweep_config.hydra.job.num = idx
            ref = task.options(name=f"affexp job {idx}", **options).remote(
                launcher.hydra_context, sweep_config, launcher.task_function, state)
            jobs[ref] = (idx, overrides, sweep_config, time.perf_counter())
        results = _gather(ray, jobs, watch)
    return [results[initial_job_idx + i] for i in range(len(job_overrides))]


def _gather(ray: Any, jobs: dict[Any, tuple[int, Sequence[str], DictConfig, float]], watch: Any) -> dict[int, JobReturn]:
    results: dict[int, JobReturn] = {}
    pending = list(jobs)
    while pending:
        try:
            ready, pending = ray.wait(pending, num_returns=1, timeout=POLL_S)
            if not ready:
                watch.check()
                continue
        except (ClusterLost, ConnectionError) as exc:
            lost = exc if isinstance(exc, ClusterLost) else ClusterLost(f"lost the Ray cluster at {watch.where} ({exc})")
            log.error("affexp: error: %s; %d jobs did not finish", lost, len(pending))
            for ref in pending:
                idx, overrides, sweep_config, _ = jobs[ref]
                results[idx] = _lost(sweep_config, overrides, lost)
            break
        idx, overrides, sweep_config, started = jobs[ready[0]]
        try:
            ret, out, err, node = ray.get(ready[0])
        except (ray.exceptions.RayError, ConnectionError) as exc:
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            lost = ClusterLost(f"job {idx} ({' '.join(filter_overrides(overrides))}) was lost on the Ray cluster "
                               f"({type(exc).__name__}: {first})")
            log.error("affexp: error: %s", lost)
            results[idx] = _lost(sweep_config, overrides, lost)
            continue
        sys.stdout.write(out)
        sys.stdout.flush()
        sys.stderr.write(err)
        sys.stderr.flush()
        log.info("%s: job %d finished on node %s in %.1f s", WHAT, idx, node[:12], time.perf_counter() - started)
        results[idx] = ret
    return results
