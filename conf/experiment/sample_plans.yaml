# @package _global_
# The thesis' sample plans (figures 7.2 and 7.3) and their executions (7.4.1): three
# scenes for each of the four goals, planned, executed with monitoring and judged by
# ground truth. Logs the results table, the per-goal metrics and a figure of every plan.
execute:
  scenarios: sample_plans
  monitor: next
