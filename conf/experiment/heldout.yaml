# @package _global_
# The scene benchmark's held-out set (docs/science.md): the same generator as
# experiment=benchmark with seed 4242 instead of the development seed 2027 on which every
# choice of method=affexp was made. The README's and docs/science.md's tables are these:
#   ./run.sh -m experiment=heldout seed=0,1,2 method=thesis,affexp
execute:
  scenarios: benchmark
  replan: true
  record: false
  generators:
    benchmark:
      seed: 4242
