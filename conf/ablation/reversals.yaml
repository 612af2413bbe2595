# @package _global_
# Ablation (docs/science.md): the search skips a step that starts by undoing the atomic step
# before it (planner.skip_reversals, affexp/planning/canonical.py): turn-left then
# turn-right is where the robot already was, and the plan without the pair is predicted
# from what it really sees there.
planner:
  skip_reversals: true
ablation:
  name: reversals
