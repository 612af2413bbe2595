# Execution, monitoring and evaluation (thesis 7.3-7.4): every scenario is planned for,
# the plan executed in the simulator, monitored, and judged by ground truth.

# What to evaluate: a scenario file packaged in affexp/scenarios/ (by name, without
# .yaml), a path to a YAML/JSON scenario file, or a generator name (its parameters are
# under generators.<name> below). The thesis' sample plans of figures 7.2/7.3 by default.
scenarios: sample_plans

# Monitoring (7.4.2). "next": after each action compare the effect now predicted for the
# next planned action with the one predicted at planning time - the thesis' method.
# "all": compare every action's prediction, the stricter variant the thesis mentions; it
# also checks the state after the last step.
monitor: next

# Plan again from what is perceived when the monitor detects a failure. Off by default to
# match the thesis, which only detected failures. When on, each scenario whose monitor
# fired is executed both ways (results carry both; metrics give both success rates).
replan: false
# Replans allowed per scenario; once spent, the last plan runs to its end. A replan that
# finds nothing lets the robot go on with the plan it had.
max_replans: 2

# Log executions to the job's rerun recording: robot and object motion on the sim_time
# timeline (scenarios one after another), planned vs observed effect per step on the
# step timeline. Costs one scan log per action; turn off for large grids if size matters.
record: true

# Parameters of the scenario generators (used only when scenarios names one).
generators:
  robustness_grid:
    # The thesis' figure 7.4: a 15 cm cube on a grid 10 cm apart in front of the robot.
    size: 0.15
    # Heavy enough to block the robot (DART: boxes of >= 5 kg do not slide under 24 N of
    # push) yet liftable; it must lie in collect.sampler.box.mass so the model knows it.
    mass: 6.0
    spacing: 0.10
    # Cube centres (robot frame at the start): the body's front face is at x = 0.225 and
    # the cube's half size 0.075, so x starts a little clear of the body; y spans the
    # robot's width and a cube width beyond on each side.
    x: [0.40, 1.20]
    y: [-0.40, 0.40]
    goal: advance
