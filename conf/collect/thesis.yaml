# The thesis' interaction phase: 1 000 relation instances per action (thesis 6.1),
# i.e. 1 000 settings of 5 actions.
defaults:
  - default
  - _self_

settings: 1000
# 40 chunks of 25: ~1 GB of raw data and features in total at 180 x 180 rays.
chunk_size: 25
