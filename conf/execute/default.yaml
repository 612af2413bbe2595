# Execution, monitoring and evaluation (thesis 7.3-7.4): every scenario is planned for,
# the plan executed in the simulator, monitored, and judged by ground truth.

# What to evaluate: a scenario file packaged in affexp/scenarios/ (by name, without
# .yaml), a path to a YAML/JSON scenario file, or a generator name (its parameters are
# under generators.<name> below). The thesis' sample plans of figures 7.2/7.3 by default.
scenarios: sample_plans
# Only the scenarios whose name matches one of these patterns (fnmatch globs, e.g.
# execute.select='[lift/pos-*,stack/neg-003]'); empty: all of them. A scenario keeps its
# index in the whole set, so its simulator seed, and with it its result, is the one a run
# over the whole set gives: a few scenes can be run again, or a change measured on the
# scenes it can affect.
select: []

# Monitoring (7.4.2). "next": after each action compare the effect id now predicted for
# the next planned action with the one predicted at planning time - the thesis' method.
# "all": compare every action's effect id, the stricter variant the thesis mentions; it
# also checks the state after the last step. "goal" (affexp): predict the rest of the plan
# from what is perceived now and detect a failure when the goal would no longer hold at its
# end (after the last step: when the perceived goal features miss it); effect ids change
# for reasons the goal does not care about (where an object shows), goal features do not.
monitor: next
# With monitor=goal: how far (in the goal's scales, affexp/planning/goals.py) the plan's end
# may miss the goal's terms before the monitor calls the plan failed - the end perceived
# after the last step, or predicted from what is perceived before it (an effect id the goal
# asks for must match whatever the slack). 0 is the strict test; method=affexp sets its own value and says why. A number applies to
# every goal; a mapping gives one per goal name, e.g. execute.monitor_slack='{approach: 0.1}'
# (goals it does not name get 0; a name that is no goal is an error).
monitor_slack: 0.0

# Plan again from what is perceived when the monitor detects a failure. Off by default to
# match the thesis, which only detected failures. When on, each scenario whose monitor
# fired is executed both ways (results carry both; metrics give both success rates).
replan: false
# Replans allowed per scenario; once spent, the last plan runs to its end. A replan that
# finds nothing lets the robot go on with the plan it had.
max_replans: 2

# Turn to look when no plan is found (affexp/execution/looking.py): the looks to make one
# by one - turns, or move-forward to look from further ahead - planning again from each
# new view (an effect goal counts the looks made), until a search finds a plan. The scanner sees 180 degrees from 20 cm ahead of the body's
# centre, so an object beside the robot is at the edge of the view or beyond it, and no
# plan can be read off that scan. E.g. [turn-left, turn-right+turn-right]: look 45 degrees
# left, then 45 degrees right of the start. The looks are real actions: the ground truth
# judges them with the plan, and the results' plan starts with them. Empty (the thesis):
# no plan is no plan.
look_around: []
# A plan found after a look counts only with at most this many atomic actions (null: any
# length) and, with look_skip_undo, only if it does not start by undoing the look's last
# turn (that plan is one from the view already searched, with a turn there and back on
# top); otherwise the robot makes the next look. On the benchmark most plans found after
# a look on scenes with no plan were 4-9 actions long or started by turning back, the
# plans that reached a goal 1-3 (docs/science.md, "Turning to look").
look_max_actions: null
look_skip_undo: false
# The goals for which a look may move forward (null: every goal); for the others the looks
# end before the first one that moves. method=affexp leaves stack out: a move with a loaded
# crane pushes a sphere under the magnet away, and drops planned from there were predicted
# to stack where nothing could be stacked on (docs/science.md, "Looking from further ahead").
look_forward_goals: null
# Looks made for the goals named here instead of look_around (and not cut by
# look_forward_goals), e.g. {stack: [lift, turn-left, turn-right+turn-right]}: a look may also
# lift what is under the magnet, since a stack needs a box on the crane first. null: every
# goal makes look_around's looks.
goal_looks: null
# A look that moves forward is made only while the rope's tension (crane.tension) is at most
# this many newtons; otherwise the looks stop before it. A load hangs 10 cm ahead of the
# body and pushes what it meets, as a loaded stack look pushed a sphere from under the
# magnet (above). The loads weigh 49-69 N (5-7 kg boxes, collect.sampler) and an empty
# magnet reads ~0, so e.g. 20 tells the two apart. null: move whatever the crane carries.
look_forward_max_tension: null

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
  # The scene benchmark (affexp/benchmark, experiment=benchmark): per goal, `positives`
  # scenes each drawn from a witness plan of <= 5 actions and kept only once the plan has
  # really reached the goal in the simulator (ground truth and the goal's own terms on what
  # the robot perceives), and `negatives` where the goal is physically impossible. The set
  # is fixed by `seed` (not the pipeline seed), so every method and pipeline seed is judged
  # on the very same scenes; it is generated once and cached under cache_dir/benchmark/.
  benchmark:
    # 2027 is the development set every choice in affexp was made on; the README and
    # docs/science.md report the held-out set seed=4242, which nobody tuned for.
    seed: 2027
    goals: [advance, approach, lift, stack]
    positives: 50
    # advance has no negatives (the world is open: one can always drive away).
    negatives: 20
    # A family may reject draws (the witness fails, objects overlap); give up after this
    # many draws per wanted scene, with a one-line error.
    max_draws: 20
    # Object ranges: those of the collection's sampler (conf/collect/default.yaml).
    objects:
      box_xy: [0.12, 0.20]
      box_z: [0.10, 0.15]
      box_mass: [5.0, 7.0]
      sphere_diameter: [0.10, 0.16]
      sphere_mass: [0.5, 2.0]
      load_xy: [0.10, 0.18]
      load_z: [0.10, 0.15]
    # Up to this many extra objects (boxes or spheres) the goal does not need, scattered
    # in this area of the start frame (m) but at least path_clearance beyond the body's
    # reach from the witness' path, so they never block the witness.
    max_distractors: 2
    distractor_area: {x: [-0.6, 2.2], y: [-1.4, 1.4]}
    path_clearance: 0.10
