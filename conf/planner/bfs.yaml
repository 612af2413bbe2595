# Breadth-first forward chaining, the thesis' Algorithm 1 (section 7.2), with the whole
# frontier of a depth sent through the model in one call per action.
name: bfs
# Longest plan considered: plans of 1..max_depth actions are tested (thesis: 5).
max_depth: 5
# first: stop at the shallowest depth holding a plan and return its best plan (smallest
#        distance to the goal); all: build the whole tree to max_depth and also list every
#        plan in the result's stats (same best plan, far more work).
mode: first
# Most nodes per model call; null sends the whole frontier at once. Set it only to cap
# memory when the feature vectors are very long.
batch_size: null
