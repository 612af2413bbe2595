# The interaction phase (thesis 6.1): in each random setting the robot perceives once,
# then runs every action once from that same initial state and records
# (entity, action, effect = after - before). This is the main job's size; `thesis.yaml`
# has the thesis' 1 000 instances per action and `debug.yaml` a few for tests.
# Where the objects go is the setting sampler's business: collect/sampler=single_object
# (the thesis' one object in front, conf/collect/sampler/) or collect/sampler=coverage.
defaults:
  - sampler: single_object
  - _self_

# Number of settings = instances per action (before dropping unstable ones). The main job
# collects the thesis' 1 000 per action (6.1): with DART physics and the analytic scanner
# that is ~95 s on 2 cores for the five actions (method=thesis), ~2.2x that with
# method=affexp's three sequence behaviours (11 simulated actions a setting instead of 5),
# and the whole job (collect, learn, plan and execute the sample scenes) 4-7 minutes.
# With 300 settings the model was clearly worse (lift and approach
# plans failed), so the smaller size is left to `collect.settings=300` or debug=tiny.
settings: 1000
# A budget, not a size: more settings than this are refused before anything is allocated.
# Every later stage holds each setting's scene and outcomes in memory (~15 KB a setting),
# so 100 000 settings (500 000 instances, 10 x collect=large) are ~1.5 GB; raise it on purpose.
max_settings: 100000
# Settings per block: the unit of parallel work and of resuming (a kill loses at most one
# block per worker), one zarr shard per array. 25 settings are ~40 MB before compression
# (~2.5 MB after) at 180 x 180 rays and 35 k features, and give 40 blocks here (enough
# to keep 2 workers busy to the end). Fixed when a dataset's store is created: resuming
# keeps the store's block size.
chunk_size: 25
# Worker processes (one simulator and extractor each). The dataset does not depend on it.
workers: 2
# joblib (local processes) or ray (a Ray cluster, or a local Ray instance; pip install affexp[ray]).
backend: joblib
# The Ray cluster to join when backend=ray: host:port of its head, "auto" (the cluster this machine
# belongs to) or ray://host:port (Ray Client); null: $RAY_ADDRESS if set, else a local instance.
ray_address: null
# Instances replayed into the job's rerun recording (scan before, motion, scan after).
record_interactions: 10
