# @package _global_
# Ablation (docs/science.md): a stack plan counts only if its last step changes what the goal
# measures by at least one of the goal's scales (planner.min_last_change,
# affexp/planning/base.py): below that the goal cannot tell the step from its parent, and the
# step only tipped a prediction over the goal's bound.
planner:
  min_last_change: {stack: 1.0}
ablation:
  name: last_change
