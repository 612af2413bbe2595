# @package _global_
# Affordances of action sequences (thesis 4.3 and 7.6). On the robustness grid (a 15 cm cube
# on every node of a 10 cm grid in front of the robot, goal advance) the robot plans, runs
# the best plan and up to two other plans of each scene, and stores every run as a sequence
# relation instance (entity at planning time, the sequence, its total effect). It reports
# the entity, behaviour and affordance equivalence classes of these runs (sequences/ in
# MLflow), learns the most frequent sequences as macro-behaviours exactly as atomic actions
# are learned, and plans every scene again with the macros as extra actions to measure what
# they buy (nodes expanded, planning time, plan depth, ground-truth success).
# The sequences stage runs after execute because this file adds the `sequences:` node (an
# experiment file cannot change `stages`: conf/config.yaml sets it after the experiment);
# stages=[collect,learn,sequences] skips the plain execute stage. That stage's results give
# the thesis' figure 7.4 map of the atomic plans.
defaults:
  - override /goal: advance

# The sequences stage plans, executes and learns macros itself (no separate execute stage).
stages: [collect, learn, sequences]

planner:
  max_depth: 5
  # Learned macro-behaviours as extra actions for the plan stage: false, or the path of a
  # macros.affexp this experiment wrote (in other runs: +planner.macros=<path>). The
  # sequences stage compares both itself and needs neither.
  macros: false

execute:
  scenarios: robustness_grid
  record: false

sequences:
  # A run reaches the goal when its execution succeeds on ground truth ("executed") or
  # whenever the planner found it ("planned", figure 7.2's discussion of planned sequences).
  reached: executed
  # Plans run per scene: the best plan and the next best minimal plans of a full bfs tree
  # (mode: all), so that one scene can show behaviour equivalence.
  alternatives: 3
  # Depth of that full tree (null: planner.max_depth). Its cost grows as 5^depth.
  alternatives_depth: null
  macros:
    # A sequence becomes a macro once it has this many instances (the thesis learned an
    # atomic action from ~1000; a macro here sees tens) ...
    min_instances: 10
    # ... of at least two actions; the most frequent max_macros of them are learned.
    min_length: 2
    max_macros: 3
    # Effect classes of a macro (null: the clusterer's n_clusters, lowered to the number
    # of instances). Few instances make few classes worth having.
    n_clusters: 4
