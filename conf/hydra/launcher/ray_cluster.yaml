# Run a sweep's jobs on a Ray cluster:  affexp -m hydra/launcher=ray_cluster classifier=svm,knn
# Needs the Ray launcher (pip install 'affexp[ray-launcher]') and a running cluster
# (`ray start --head` on one machine, `ray start --address=<head>:6379` on the others).
# As with SLURM, point tracking.uri at an MLflow server and cache_dir at shared storage.
defaults:
  - ray

ray:
  init:
    address: auto      # join the cluster this machine belongs to
  remote:
    num_cpus: 2        # collection uses collect.workers processes
