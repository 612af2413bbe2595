# @package _global_
# Ablation (docs/science.md): the monitor compares predictions in the goal's features
# (execute.monitor=goal) instead of effect ids, forgiving a near miss of the plan's end
# (execute.monitor_slack; conf/method/affexp.yaml says why). One slack for every goal, as
# measured for the ablation table (held-out 4242, seed 0: precision / recall 100 / 100 %,
# with the slack after the last step only and again, the same to the scene, with it before
# the last step too: runs 2026-12-21/14-49-09, 23-05-09); method=affexp gives advance 3 and
# stack none.
execute:
  monitor: goal
  monitor_slack: 0.1
ablation:
  name: monitor
