# @package _global_
# debug=tiny on the built-in pure-numpy kinematic world instead of DART: the fastest way to
# run the whole pipeline (used by the test suite's smoke runs).
defaults:
  - tiny
  - override /simulator: kinematic
