# Ten times the thesis: 10 000 settings x 5 actions = 50 000 relation instances
# (`./run.sh collect=large`). More interactions are the cheapest lever the planner has;
# the thesis' 1 000 per action is a floor, not a ceiling.
#
# Measured with tests/benchmarks/bench_scaling.py at this size in the kinematic world
# (2 workers, 180 x 180 scans, 35 103 features; see the README's cost curves): 938 MB on
# disk, collection peak memory 0.9 GB (driver and workers), learning 12 minutes and 1.9 GB
# at most, because it reads one action's relevant columns at a time. In DART add the
# physics: ~22 ms of CPU per instance, i.e. about 10 more minutes on 2 idle cores.
defaults:
  - default
  - _self_

settings: 10000
# 400 blocks of 25 settings (the default), ~2.3 MB each on disk.
chunk_size: 25
workers: 2
# Replaying interactions into rerun is per instance; a handful is enough to look at.
record_interactions: 10
