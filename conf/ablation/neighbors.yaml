# @package _global_
# Ablation (docs/science.md): the effect of the nearest training instances of the
# predicted class instead of the class prototype (affexp/learning/effect_predictors.py).
defaults:
  - override /effect_predictor: neighbors
ablation:
  name: neighbors
