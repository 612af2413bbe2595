# @package _global_
# Ablation (docs/science.md): the monitor compares predictions in the goal's features
# (execute.monitor=goal) instead of effect ids, forgiving a near miss of the plan's end
# (execute.monitor_slack; conf/method/affexp.yaml says why). One slack for every goal, as
# measured for the ablation table (held-out 4242, seed 0: precision / recall 100 / 100 %,
# when the slack held after the last step only); method=affexp gives advance 3 and stack none.
execute:
  monitor: goal
  monitor_slack: 0.1
ablation:
  name: monitor
