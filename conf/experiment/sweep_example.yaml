# @package _global_
# A small example sweep: k-means with 10/20/30 clusters x SVM / random forest, six jobs run two
# at a time by the joblib launcher. All six share one collected dataset (same collect config,
# same stage-cache key), so only learning and planning are repeated. Run it with
#   affexp -m experiment=sweep_example
# and compare the child runs side by side under the sweep's parent run in the MLflow UI.
# On a cluster swap the launcher: hydra/launcher=slurm (pip install 'affexp[submitit]') or
# hydra/launcher=ray_cluster (pip install 'affexp[ray]'); see the README's "On several machines".
defaults:
  - override /hydra/launcher: joblib

hydra:
  sweeper:
    params:
      clusterer.n_clusters: 10,20,30
      classifier: svm,random_forest
  launcher:
    n_jobs: 2
