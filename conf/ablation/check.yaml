# @package _global_
# Ablation (docs/science.md): the plan check (planner.min_agreement, affexp/planning/plan_check.py)
# - a plan counts only if most of its replays with the most similar training instances reach
# the goal too. The replays need those instances, so this adds the neighbour effect
# predictor as well: compare `ablation=check` with `ablation=neighbors`.
defaults:
  - override /effect_predictor: neighbors
planner:
  min_agreement: 0.6
ablation:
  name: check
