# @package _global_
# Ablation (docs/science.md, "The crane for lift and drop, again"): lift and drop always
# see the rope's tension and the encoders among their relevant entity features, besides
# ReliefF's top n_features. method=affexp also weighs the tension 100 times in their
# neighbours (learn.action_effect_predictors); the thesis' mean prototypes have no
# neighbours, so on method=thesis this is the features alone.
learn:
  always_relevant: {lift: [encoders, crane], drop: [encoders, crane]}
ablation:
  name: crane
