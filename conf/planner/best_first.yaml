# A* over the same plan tree (the improvement thesis section 7.7 asks for): nodes are
# expanded in order of depth + weight * h, where h is a lower bound on the actions still
# needed (from how far each goal feature is and how much one action can change it), and
# nodes that cannot reach the goal within max_depth are never expanded. It returns the
# same best plan as bfs. How much it saves depends on the goal: many times fewer
# expansions when the goal is far in feature terms (advance, stack), none when one
# action could satisfy it from anywhere (lift). The bounds come from the model's
# effect_bounds(); a model without it gets no pruning (bfs's expansions).
name: best_first
# Longest plan considered.
max_depth: 5
# Heuristic weight in the expansion order (>= 0). 1 = A*; > 1 reaches a first plan sooner;
# 0 = breadth-first order with pruning. The returned plan does not depend on it.
weight: 1.0
# Give up after expanding this many nodes (the result then says stats.truncated: true).
max_nodes: 10000
# Most nodes per model call; null sends every node of a batch at once.
batch_size: null
