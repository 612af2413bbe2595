# @package _global_
# Ablation (docs/science.md, "Turning to look"): when the first search finds no plan, look
# 45 degrees left and plan again, then 45 degrees right of the start and plan once more
# (affexp/execution/looking.py).
execute:
  look_around: [turn-left, turn-right+turn-right]
ablation:
  name: looks
