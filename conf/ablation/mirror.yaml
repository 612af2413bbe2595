# @package _global_
# Ablation (docs/science.md): every turn also learned from the other turn's instances,
# mirrored (learn.mirror, affexp/learning/mirror.py) - the robot and its physics are
# symmetric about its heading. The thesis has no sequence behaviours, so only the two turns.
learn:
  mirror: [turn-left, turn-right]
ablation:
  name: mirror
