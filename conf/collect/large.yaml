# Ten times the thesis: 10 000 settings x 5 actions = 50 000 relation instances
# (`./run.sh collect=large`). More interactions are the cheapest lever the planner has;
# the thesis' 1 000 per action is a floor, not a ceiling.
#
# Measured with tests/benchmarks/bench_scaling.py (2 workers on 2 shared cores, 180 x 180
# scans, 35 103 features; see the README's cost curves): ~1 GB on disk in the zarr store
# (kinematic world: 0.94 GB), and the learn stage's peak memory stays below 4 GB because
# it reads one action's relevant columns at a time. DART physics takes ~22 ms of CPU per
# instance, so on 2 idle cores the collection takes about 15 minutes.
defaults:
  - default
  - _self_

settings: 10000
# 50 settings per block: 200 blocks, each a 5 MB write (zarr shards of 250 instances).
chunk_size: 50
workers: 2
# Replaying interactions into rerun is per instance; a handful is enough to look at.
record_interactions: 10
