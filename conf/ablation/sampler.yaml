# @package _global_
# Ablation (docs/science.md): where the robot tries its actions - the coverage sampler
# (objects also under the magnet and one action away from it, two-object settings).
# `method=thesis ablation=sampler` is the thesis with this one change.
defaults:
  - override /collect/sampler: coverage
ablation:
  name: sampler
