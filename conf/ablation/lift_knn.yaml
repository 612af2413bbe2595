# @package _global_
# Ablation (docs/science.md): lift's effect class from its five nearest training situations
# (distance-weighted k-NN on the relevant entity features, learn.action_classifiers) instead
# of the SVM; every other action keeps the config group's classifier.
learn:
  action_classifiers:
    lift: {name: knn, n_neighbors: 5, weights: distance}
ablation:
  name: lift_knn
