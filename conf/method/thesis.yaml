# @package _global_
# The thesis' method as written (chapters 6-7), to compare every change against: the
# robot tries its actions on one object in front (6.1), effect classes by k-means with
# k = 20 from random samples (6.2.2), mean prototypes, ReliefF's top 1 500 entity
# features (6.2.3), one SVM per action (6.2.4), next entity = entity + prototype, plain
# breadth-first forward chaining to depth 5 (Algorithm 1) and the effect-id monitor
# (7.4.2). `./run.sh method=thesis` runs it end to end.
defaults:
  - override /collect/sampler: single_object
  - override /clusterer: kmeans
  - override /classifier: svm
  - override /effect_predictor: prototype
  - override /planner: bfs

method:
  name: thesis
learn:
  prototype: mean
  kind_weights: {}
  relevance_max_change: null
  null_effect: null
  min_class_size: 0
  instances_per_class: null
  class_weight: null
execute:
  monitor: next
planner:
  min_agreement: null
