# @package _global_
# The scene benchmark (issue "Plans that work", docs/science.md): every goal on scenes
# nobody tuned for - random objects, sizes, yaws and positions with distractors - each
# solvable scene with a witness plan verified in the simulator, plus unsolvable ones.
# Run it for the three pipeline seeds and both methods with
#   ./run.sh -m experiment=benchmark seed=0,1,2 method=thesis,affexp
execute:
  scenarios: benchmark
  # the stricter monitor and replanning are part of the evaluation: their effect is
  # reported beside the first plan's success
  replan: true
  # one scan per action of ~300 scenes makes a ~1 GB recording; the search trees are kept
  record: false
