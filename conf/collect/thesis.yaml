# The thesis' interaction phase: 1 000 relation instances per action (thesis 6.1),
# i.e. 1 000 settings of 5 actions.
defaults:
  - default
  - _self_

settings: 1000
# 40 blocks of 25 settings: ~100 MB on disk at 180 x 180 rays (zarr, blosc/zstd: raw scans
# in mm, entities and effects), measured 96 MB with DART.
chunk_size: 25
