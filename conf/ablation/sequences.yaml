# @package _global_
# Ablation (docs/science.md): three sequence behaviours - two moves forward, a turn then a
# move - tried in every setting and learned as actions of their own (collect.sampler.sequences,
# affexp/simulators/behaviours.py), so that the planner predicts them from a real entity in
# one step. `method=thesis ablation=sequences` is the thesis with this one change (its
# single_object sampler tries them in its own settings).
collect:
  sampler:
    sequences: [move-forward+move-forward, turn-left+move-forward, turn-right+move-forward]
ablation:
  name: sequences
