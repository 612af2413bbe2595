# @package _global_
# A tiny, fast variant of whatever else is selected, for tests and smoke runs (seconds, not
# minutes): a coarse 90 x 90 scan (3 x 3 rays per grid cell still gives 9 normals per
# histogram), a handful of settings, few entity features, shallow search. (With so few
# instances the learning stage lowers any clusterer's k to the number of instances.)
simulator:
  scanner:
    rows: 90
    cols: 90
collect:
  settings: 12
  chunk_size: 4
  workers: 1
learn:
  relieff:
    n_features: 200
  # A dozen instances per action: method=affexp's class sizes (instances_per_class: 30,
  # min_class_size: 10) would leave one effect class per action; cluster as the thesis does.
  instances_per_class: null
  min_class_size: 0
planner:
  max_depth: 3
