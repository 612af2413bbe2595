# A* over the same plan tree (the improvement thesis section 7.7 asks for): nodes are
# expanded in order of depth + weight * h, where h is a lower bound on the actions still
# needed (from how far each goal feature is and how much one action can change it), and
# nodes that cannot reach the goal within max_depth are never expanded. It returns the
# same best plan as bfs. How much it saves depends on the goal: many times fewer
# expansions when the goal is far in feature terms (advance, stack), none when one
# action could satisfy it from anywhere (lift). The bounds come from the model's
# effect_bounds(); a model without it gets no pruning (bfs's expansions).
# The budget, compact states, no-op pruning and merging work as in bfs (see bfs.yaml).
name: best_first
# Longest plan considered.
max_depth: 5
# Heuristic weight in the expansion order (>= 0). 1 = A*; > 1 reaches a first plan sooner;
# 0 = breadth-first order with pruning. The returned plan does not depend on it.
weight: 1.0
# The node budget: most nodes expanded; the open list is cut to what can still be expanded.
# A search that reaches it says "budget exhausted after N nodes at depth d" and returns the
# best plan found so far, if any (stats.truncated: true). 10 000: as bfs.
max_nodes: 10000
# The memory budget of the search's states, open list, tree and temporaries, checked before
# the search starts (the node budget is lowered to what fits). 512 MB: as bfs.
max_memory_mb: 512
# Most nodes per model call; null: as many as fit in 64 MB of temporaries.
batch_size: null
# Compact states, no-op pruning and state merging: as bfs (see bfs.yaml for the why of each
# default). All false: A* over Algorithm 1's tree.
compact: true
prune_noops: true
noop_tolerance: 0.02
merge_states: true
merge_tolerance: 1.0e-6
# The plan check (affexp/planning/plan_check.py): a plan counts only if, replayed with the real
# effects of the `rollouts` most similar training instances of each step's action (rank 1, 2, ...),
# at least min_agreement of the replays reach the goal too; otherwise the search goes on.
# null: no check (the thesis). Needs effect_predictor=neighbors (the instances are what is replayed).
min_agreement: null
# 5: the replays see the five most similar situations; more makes the share finer and the
# check slower (one neighbour search per rollout and step).
rollouts: 5
# The plan check's budget: the most plans checked in one search. Once that many plans that
# reach the goal in prediction have all been turned down, the search ends with no plan (each
# check is one more chance that a wrong plan agrees by luck, and replanning costs time with
# it). null: no limit, checks go on to max_depth. method=affexp sets 24.
max_plans_checked: null
# With sequence behaviours (collect.sampler.sequences): skip a step that, with the atomic
# action before it, starts a learned sequence - the twin plan taking the sequence one step
# sooner predicts it from a less drifted entity (affexp/planning/canonical.py). true: every
# learned sequence; a list: only those (e.g. [move-forward+move-forward]); false: every
# order is searched.
prefer_sequences: false
# Skip a step that starts by undoing the atomic step before it (two actions whose mean
# encoder effects, as learned, cancel: turn-left then turn-right): the plan without the pair
# is predicted from the entity really seen there, not from a predicted view that lost what
# the first turn took out of sight (affexp/planning/canonical.py). false: Algorithm 1's tree.
skip_reversals: false
# A plan counts only if its last step changes what the goal measures by at least this many of
# the goal's scales (its tolerance, or 5 % of the feature's maximum change for bounds): below
# 1 the goal cannot tell the last step's prediction from its parent's, which was no plan, so
# the step only tipped a prediction over the bound. A number for every goal or a mapping by
# goal name ({stack: 1.0}); null: no such rule (the thesis). method=affexp sets {stack: 1.0}.
min_last_change: null
