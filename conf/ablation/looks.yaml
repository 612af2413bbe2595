# @package _global_
# Ablation (docs/science.md, "Turning to look"): when the first search finds no plan, look
# 45 degrees left and plan again, then 45 degrees right of the start and plan once more
# (affexp/execution/looking.py). A plan found after a look counts only with at most 3
# atomic actions and if it does not start by undoing the look's turn; then, but for stack,
# face ahead, move forward and look there the same way (method=affexp's setting).
# Stack's own looks (method=affexp's execute.goal_looks, lift first) are not part of it:
# the thesis rows of docs/science.md were measured without them.
execute:
  look_around: [turn-left, turn-right+turn-right, turn-left+move-forward, turn-left, turn-right+turn-right]
  look_forward_goals: [advance, approach, lift]
  look_max_actions: 3
  look_skip_undo: true
ablation:
  name: looks
