# @package _global_
# Ablation (docs/science.md): the monitor compares predictions in the goal's features
# (execute.monitor=goal) instead of effect ids.
execute:
  monitor: goal
ablation:
  name: monitor
