"""The Hydra launcher that runs every job of a sweep as a Ray task on a running cluster.

``affexp -m classifier=svm,knn hydra/launcher=ray_cluster`` joins the cluster
(``hydra.launcher.address``, else ``$RAY_ADDRESS``, else ``auto``), composes every job's
config here, submits each job as a task of ``hydra.launcher.num_cpus`` CPUs and returns
the jobs' results as Hydra's launchers do, so the sweep's MLflow parent run (the
:class:`affexp.sweeps.MlflowSweepCallback`) gets one child run per job, as with the joblib
launcher. What each job prints is collected on its node and printed here, as one block
per job, when the job ends.

On the node, a job runs in the sweep's working directory (``hydra.runtime.cwd``) if that
directory exists there (this machine, or storage the nodes share) - so relative output
folders and the default MLflow store are the sweep's own - and in the node's working
directory otherwise; the variables of ``hydra.launcher.pass_env`` (``AFFEXP_CACHE``,
``MLFLOW_TRACKING_URI``) come along through Ray's runtime environment. Nodes need affexp
and the plugins the jobs use installed, nothing else of this machine.

A job lost with its node (or the whole cluster) is a failed job: Hydra's sweeper reports
it, and its child run is ended KILLED when the sweep ends.

Why not hydra-ray-launcher's ``hydra/launcher=ray``: it always passes ``object_store_memory``
to ``ray.init``, which Ray refuses when joining a running cluster, pins ``cloudpickle<3``
(MLflow needs 3) and pulls in boto3 for its AWS launcher; its jobs also run in whatever
directory the node was started from and print through Ray's log streaming, line by line.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from hydra.core.utils import JobReturn
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig


class RayClusterLauncher(Launcher):
    def __init__(self, address: Any = None, num_cpus: float = 2, pass_env: Sequence[str] = (),
                 init: Any = None, remote: Any = None) -> None:
        self.address = None if address is None else str(address)
        self.num_cpus = float(num_cpus)
        self.pass_env = [str(v) for v in pass_env]
        self.init = dict(init or {})
        self.remote = dict(remote or {})
        self.config: DictConfig | None = None
        self.task_function: TaskFunction | None = None
        self.hydra_context: HydraContext | None = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config = config
        self.hydra_context = hydra_context
        self.task_function = task_function

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from . import _core  # Ray is imported only when a sweep uses this launcher

        return _core.launch(self, job_overrides, initial_job_idx)
