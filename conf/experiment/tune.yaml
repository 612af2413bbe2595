# @package _global_
# Tune the learning settings for planning success with Hydra's Optuna sweeper:
#   affexp -m experiment=tune                       (pip install 'affexp[tune]')
# Each trial is a job of the sweep - one MLflow child run under the sweep's parent run -
# that learns a model with the sampled clusterer, prototype and classifier settings, plans
# and executes the sample scenes, and returns execute/all/goal_reached_rate (the fraction
# of solvable scenes whose goal was reached; a scene without a plan counts as not reached)
# for Optuna's TPE sampler to maximise. All trials share the one collected dataset.
# Best settings: runs/multirun/<date>/<time>/optimization_results.yaml, and the MLflow UI.
# Fewer trials: hydra.sweeper.n_trials=8; other ranges: override hydra.sweeper.params.<key>.
defaults:
  - sample_plans
  - override /hydra/sweeper: optuna
  - override /hydra/sweeper/sampler: tpe

# The metric the task function returns to the sweeper (see affexp.app.hydra_entry).
objective: execute/all/goal_reached_rate

hydra:
  sweeper:
    direction: maximize
    study_name: affexp-tune
    n_trials: 16
    n_jobs: 1              # trials per batch; the basic launcher runs a batch one job at a time
    max_failure_rate: 0.5  # a trial whose settings fail (one-line error) is a failed trial
    sampler:
      seed: ${seed}
    params:
      clusterer: choice(kmeans, agglomerative)
      clusterer.n_clusters: int(interval(5, 40))
      learn.prototype: choice(mean, medoid)
      classifier: choice(svm, random_forest, knn)
