# @package _global_
# Ablation (docs/science.md): the 2 % relevance rule with 2 m as the maximum change of the
# distance features instead of the scanner's 8 m range (learn.relevance_max_change), so
# that changes of 4 cm and more count - a box arriving under the magnet changes the
# nearest rows by 10-15 cm. `method=thesis ablation=relevance` is the thesis with this one change.
learn:
  relevance_max_change: {scan.min: 2.0, scan.max: 2.0, scan.mean: 2.0}
ablation:
  name: relevance
