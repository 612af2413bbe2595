# @package _global_
# Ablation (docs/science.md): the monitor compares predictions in the goal's features
# (execute.monitor=goal) instead of effect ids, forgiving a near miss after the last step
# as method=affexp does (execute.monitor_slack; conf/method/affexp.yaml says why).
execute:
  monitor: goal
  monitor_slack: 0.1
ablation:
  name: monitor
