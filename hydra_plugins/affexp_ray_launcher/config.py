"""The launcher's config node, ``hydra/launcher=ray_cluster`` (registered in Hydra's ConfigStore)."""

# No ``from __future__ import annotations``: Hydra's plugin scan executes this module
# without registering it in sys.modules first, and dataclasses then cannot resolve string
# annotations; OmegaConf reads the real types.
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore


@dataclass
class RayClusterLauncherConf:
    _target_: str = "hydra_plugins.affexp_ray_launcher.ray_cluster_launcher.RayClusterLauncher"
    # The cluster to join: host:port of the head, auto (the cluster this machine belongs
    # to) or ray://host:port (the head's Ray Client server). null: $RAY_ADDRESS, else auto.
    address: Optional[str] = None
    # CPUs Ray reserves for each job: its collection runs collect.workers processes
    # (2 by default), learning and planning one.
    num_cpus: float = 2
    # Environment variables of the sweep's own environment that its jobs get on the nodes
    # (those that are set): where the stage cache and the MLflow store are.
    pass_env: List[str] = field(default_factory=lambda: ["AFFEXP_CACHE", "MLFLOW_TRACKING_URI"])
    # More ray.init arguments (namespace, runtime_env, ...).
    init: Dict[str, Any] = field(default_factory=dict)
    # More options of each job's task (resources, memory, runtime_env, max_retries, ...).
    remote: Dict[str, Any] = field(default_factory=dict)


ConfigStore.instance().store(group="hydra/launcher", name="ray_cluster", node=RayClusterLauncherConf,
                             provider="affexp")
