# Run a sweep's jobs as SLURM jobs:  affexp -m hydra/launcher=slurm clusterer.n_clusters=10,20,30
# Needs the submitit launcher (pip install 'affexp[submitit]') and, for the MLflow store, a
# tracking server every node can reach (tracking.uri=http://<host>:5000; see the README) -
# the SQLite file under runs/ is for one machine. The stage cache (cache_dir) must be on
# storage the nodes share so that jobs with the same collection config reuse one dataset.
defaults:
  - submitit_slurm

timeout_min: 120       # one job: collect + learn + evaluate at the default size takes minutes
cpus_per_task: 2       # collection uses collect.workers processes
mem_gb: 8              # the thesis-size dataset is memory-mapped; learning peaks below 1 GB
partition: null        # your cluster's partition
array_parallelism: 16  # jobs of one sweep running at once
