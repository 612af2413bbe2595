# @package _global_
# The thesis' robustness analysis (figure 7.4 and 7.4.2): a 15 cm cube on a grid of
# positions 10 cm apart in front of the robot, the advance goal, plans of at most 5
# actions. The best plan per cell is drawn as a map; cells whose execution failed
# (monitor detection or ground truth) are circled.
defaults:
  - override /goal: advance

planner:
  max_depth: 5

execute:
  scenarios: robustness_grid
  monitor: next
  # 81 executions: the motion recording alone is large; the results and map carry the story.
  record: false
