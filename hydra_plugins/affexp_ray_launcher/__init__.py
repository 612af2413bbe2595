"""``hydra/launcher=ray_cluster``: each job of a sweep as a Ray task on a running cluster.

A Hydra launcher plugin (found by Hydra's scan of the ``hydra_plugins`` namespace, shipped
with affexp). See :mod:`.ray_cluster_launcher` for what it does and why it is not
hydra-ray-launcher.
"""
