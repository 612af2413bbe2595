"""affexp's sweep callback as Hydra's own config, ``hydra/callbacks: mlflow_sweep``.

One MLflow parent run per sweep and a child run per job (:mod:`affexp.sweeps`). Hydra builds
its callbacks from ``hydra.callbacks.<name>._target_`` before any affexp code runs, so this
hook of Hydra's - not an affexp component: nothing to choose, no entry point - cannot go
through the registry. It is stored in Hydra's ConfigStore here, where Hydra's plugin scan
finds it (as the ray_cluster launcher's config is), so that ``conf/`` selects everything by
name and carries no import path.
"""

from hydra.core.config_store import ConfigStore

ConfigStore.instance().store(group="hydra/callbacks", name="mlflow_sweep",
                             node={"mlflow_sweep": {"_target_": "affexp.sweeps.MlflowSweepCallback"}},
                             provider="affexp")
