# @package _global_
# affexp's method: the thesis' pipeline with the changes that the scene benchmark showed to
# make plans reach their goals (docs/science.md has the ablation: every change alone and
# together against method=thesis). Each change is its own component or setting, so any of
# them can be switched back on the command line.
defaults:
  - override /collect/sampler: coverage
  - override /clusterer: kmeans
  - override /classifier: svm
  - override /effect_predictor: neighbors
  - override /planner: bfs

method:
  name: affexp
learn:
  prototype: mean
  kind_weights: {}
  null_effect: 0.002
  min_class_size: 10
  instances_per_class: 30
  class_weight: balanced
  # The 2 % relevance rule with 2 m (the 1.2 m area ahead and what five actions reach) as
  # the distance features' maximum change instead of the scanner's 8 m range, so changes
  # from 4 cm count instead of 16 cm: a box arriving under the magnet changes the nearest
  # rows by 10-15 cm, and without these cells move-forward could never be predicted to
  # bring anything there (multi-step lift and stack plans). Development set, seed 0:
  # success 44.5 -> 52.0 %, right decisions 56.2 -> 60.8 % (docs/science.md).
  relevance_max_change: {scan.min: 2.0, scan.max: 2.0, scan.mean: 2.0}
collect:
  sampler:
    # Three sequence behaviours tried in every setting besides the five actions, learned and
    # planned with as actions of their own (thesis 4.3; affexp/simulators/behaviours.py): two
    # moves forward, and a turn then a move (the approach shape of figure 7.2). A plan's effect
    # after "turn, then forward" is then predicted from the real entity in one step instead of
    # from a predicted one, which drifts off the data. Development set, seed 0: success
    # 52.0 -> 64.0 %, right decisions 60.8 -> 70.0 %; lift and stack scenes that need two or
    # more moves first 0 -> 22 of 47 (docs/science.md). Costs 2.2x the collection's simulated
    # actions (11 instead of 5 a setting) and 8 instead of 5 actions to learn and search.
    sequences: [move-forward+move-forward, turn-left+move-forward, turn-right+move-forward]
execute:
  monitor: goal
# The plan check (affexp/planning/plan_check.py): a plan counts only if at least 3 of its 5
# replays with the most similar training instances reach the goal too. Chosen on the
# development set (seed 2027, docs/science.md): 0.6 cut the plans on approach and stack
# negatives from 75-80 % to 5-10 % for 5.5 points of success on positives; 0.4 kept 15-30 %.
planner:
  min_agreement: 0.6
  rollouts: 5
  # ... and at most 64 plans are checked in one search (affexp/planning/plan_check.py): a
  # plan found after that many disagreeing ones is mostly luck. Development set, seed 0: the
  # plans that reached their goal came after a median of 1 check (3 of 128 after more than
  # 64), the plans on scenes without a plan after 10-600; see docs/science.md for the run.
  max_plans_checked: 64
  # A step that starts by undoing the turn before it (turn-left then turn-right, or
  # turn-right+move-forward) is skipped (affexp/planning/canonical.py): the plan without the
  # pair plans from the view really seen there, while through the pair the box the first
  # turn took out of sight is gone from the predicted view and a plan drives into it.
  # Development set, seed 0: advance 74 -> 82 %, right decisions 70.0 -> 70.8 %, executed
  # plans reaching the goal 82 -> 84 %, stack negatives with a plan 20 -> 15 %.
  skip_reversals: true
