# Breadth-first forward chaining, the thesis' Algorithm 1 (section 7.2), a level's nodes sent
# through the model in chunks (one call per action and chunk). With compact, prune_noops and
# merge_states all false it is Algorithm 1 as written; the defaults return the same plans
# (checked on the thesis' sample scenes by tests/benchmarks/bench_planning.py) many times
# faster and in bounded memory.
name: bfs
# Longest plan considered: plans of 1..max_depth actions are tested (thesis: 5).
max_depth: 5
# first: stop at the shallowest depth holding a plan and return its best plan (smallest
#        distance to the goal); all: build the whole tree to max_depth and also list every
#        plan in the result's stats (same best plan, far more work; with prune_noops and
#        merge_states on, plans that go on from a no-op step or a merged state are not listed).
mode: first
# The node budget: most nodes expanded. A search that reaches it stops with
# "budget exhausted after N nodes at depth d" (stats.status: budget_exhausted), never with
# "no plan within depth". 10 000 is 12x the complete depth-5 tree of Algorithm 1 (781
# expansions), so thesis-depth searches never reach it, while a deep search
# (planner.max_depth=100) with the thesis model ends in 1-14 s (at depth 9-15 when the
# budget stops it), under 600 MB of RSS with the model loaded.
max_nodes: 10000
# The memory budget of the search's own states, tree and temporaries (not the model). Checked
# before the search starts: the node budget is lowered to what fits, so that no max_depth or
# max_nodes can exhaust memory. 512 MB holds 16 400 compact thesis-size nodes (3 200 features)
# or 1 660 full 35 103-feature ones (more than the 781 of a full depth-5 tree), and keeps a
# job with the loaded thesis model (~330 MB) under 1 GB.
max_memory_mb: 512
# Most nodes per model call; null: as many as fit in 64 MB of temporaries (or an eighth of
# max_memory_mb). Only a memory or latency knob: the plan does not depend on it.
batch_size: null
# Carry only the features the search can read (the actions' relevant entity features and the
# goal's), when the model says which they are (AffordanceModel does): 3 196 of 35 103 for the
# thesis model. Same predictions and goal tests; false keeps full vectors.
compact: true
# Do not expand a node whose step changed nothing: every feature the step writes moved by at
# most noop_tolerance x its max_change (a lift with nothing under the magnet). Its parent reaches
# all it could, one step sooner; the node itself is still goal-tested.
prune_noops: true
# 0.02: the thesis' 2 % relevance threshold - an effect below it is noise by the same rule that
# decides which features an action affects.
noop_tolerance: 0.02
# Expand each state once: nodes whose states agree within merge_tolerance x max_change on every
# carried feature (the same state reached by two orders of the same steps) are merged, keeping
# the best path (shallowest, then smallest goal error, then queue order).
merge_states: true
# 1e-6 (8 um of an 8 m range): equal up to float rounding. Predicted states that differ by more
# are different predictions and stay apart, so merging never changes the plan; coarser grids
# merged no more states on the thesis model (its states differ by whole prototypes).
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
