# affexp main config. Every extension point is a config group whose option file name is
# the component's registered entry-point name (clusterer=kmeans -> conf/clusterer/kmeans.yaml
# with `name: kmeans`). Stage settings are plain nodes below; experiment/ and debug/ files
# override them for a whole study or a tiny fast variant.
defaults:
  - _self_   # first, so that experiment/ and debug/ files can override seed, stages, ...
  - simulator: dart
  - features: range_grid
  - clusterer: kmeans
  - classifier: svm
  - effect_predictor: prototype
  - planner: bfs
  - goal: advance
  - collect: default
  - learn: default
  - execute: default
  # The thesis' method (method=thesis) or affexp's (method=affexp, the default): which
  # sampler, clusterer, effect predictor, planner and monitor, with their settings.
  - method: affexp
  - ablation: null
  - experiment: null
  - debug: null
  # One MLflow parent run per sweep, a child run per job (affexp/sweeps.py; the callback's
  # config is Hydra's own, hydra_plugins/affexp_searchpath/sweep_callback.py).
  - override hydra/callbacks: mlflow_sweep
  - override hydra/job_logging: affexp

# One seed drives DART, numpy and scikit-learn (every stage derives its own streams from it).
seed: 0

# Stages to run, in order. A stage whose output for the same config already exists under
# cache_dir is loaded instead of recomputed (keyed by the hash of the config it depends on).
stages: [collect, learn, plan, execute]
cache_dir: ${oc.env:AFFEXP_CACHE,${hydra:runtime.cwd}/runs/cache}

# Explicit earlier outputs to use instead of running (or finding in cache_dir) the stage:
# dataset - a collect stage folder; model - a model.affexp file, a learn stage folder, an
# MLflow model folder, an MLflow run id, runs:/<run id>/model, models:/<name>/<version>,
# models:/<name>@<alias> or models:/<model id> (the same URIs mlflow.pyfunc.load_model takes).
inputs:
  dataset: null
  model: null

tracking:
  # null -> $MLFLOW_TRACKING_URI if set, else sqlite:///<cwd>/runs/mlflow.db (embedded, no server).
  uri: null
  experiment: affexp
  # Register the model the learn stage logs as a new version of model_name in the MLflow
  # model registry (models:/<model_name>/<version>). A flag of the job, not of the model:
  # it is not part of the learn stage's cache key, so flipping it never refits.
  register_model: false
  model_name: affexp-affordances

recording:
  # One rerun .rrd per job in its output directory, attached to the MLflow run.
  enabled: true

hydra:
  # One folder per job and per sweep, never shared: affexp.unique_dir adds -1, -2, ... to a
  # folder that already exists (two jobs in the same second), see affexp/run_dirs.py.
  run:
    dir: ${affexp.unique_dir:runs/${now:%Y-%m-%d}/${now:%H-%M-%S}}
  sweep:
    dir: ${affexp.unique_dir:runs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}}
    subdir: ${hydra.job.num}
  job:
    name: affexp      # the log file (affexp.log) and the help text say affexp, not the module name
    chdir: false
