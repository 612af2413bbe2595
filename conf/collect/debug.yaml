# A few settings for tests and smoke runs: seconds with the kinematic simulator. Shrinking
# the scanner is the simulator's business (conf/debug/*.yaml overrides simulator.scanner).
defaults:
  - default
  - _self_

# 6 settings x 5 actions = 30 instances, in 3 chunks so that resuming and parallelism
# are exercised.
settings: 6
chunk_size: 2
workers: 1
record_interactions: 2
