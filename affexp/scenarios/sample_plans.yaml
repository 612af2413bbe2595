# The thesis' sample plans (figures 7.2 and 7.3): three scenes for each of the four goals,
# and the second stacking scene of figure 7.3 b (two boxes, the crane empty).
# Geometry (affexp/simulators/spec.py): the robot's body spans x in [-0.225, 0.225] and
# y in [-0.165, 0.165]; the magnet hangs at x = 0.325, y = 0; move-forward is 0.40 m and
# a turn 45 deg. Object sizes and masses lie in the ranges the collection samples
# (conf/collect/sampler/): boxes 5-7 kg block the robot but can be lifted, spheres of
# 1 kg roll away when pushed.
scenarios:
  # ---- advance: 1.2 m forward, heading kept (figure 7.2, first row)
  - name: advance/clear
    goal: advance
    expect_plan: true
    scene: {objects: []}
  - name: advance/sphere-ahead
    goal: advance
    expect_plan: true
    scene:
      objects:
        - {shape: sphere, size: [0.15], position: [0.70, 0.0], mass: 1.0}
  - name: advance/box-blocking
    goal: advance
    expect_plan: true
    scene:
      # 12.5 cm in front of the body: a move-forward is blocked, the plan must get around it
      objects:
        - {shape: box, size: [0.20, 0.20, 0.15], position: [0.45, 0.0], mass: 6.0}

  # ---- approach: something close in the lower-middle cells (figure 7.2, second row)
  - name: approach/left
    goal: approach
    expect_plan: true
    scene:
      # 45 deg to the left, 0.85 m from the body centre: turn left, then move forward
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.60, 0.60], mass: 6.0}
  - name: approach/ahead
    goal: approach
    expect_plan: true
    scene:
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.85, 0.0], mass: 6.0}
  - name: approach/right
    goal: approach
    expect_plan: true
    scene:
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.60, -0.60], mass: 6.0}

  # ---- lift: the rope tension rises (figure 7.3, first row)
  - name: lift/box-ahead
    goal: lift
    expect_plan: true
    scene:
      # one move-forward (0.40 m) brings the magnet (x = 0.325) over its centre
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.725, 0.0], mass: 6.0}
  - name: lift/box-left
    goal: lift
    expect_plan: true
    scene:
      # 45 deg to the left at 0.725 m: turn left, move forward, lift
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.513, 0.513], yaw: 0.785398, mass: 6.0}
  - name: lift/sphere-only
    goal: lift
    expect_plan: false
    scene:
      # no liftable object: the thesis finds no plan (figure 7.3 c)
      objects:
        - {shape: sphere, size: [0.15], position: [0.60, 0.0], mass: 1.0}

  # ---- stack: a box on the crane, another box ahead; the centre cells get close
  #      (figure 7.3, second row)
  - name: stack/box-under-magnet
    goal: stack
    expect_plan: true
    scene:
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.34, 0.0], mass: 6.0}
      crane_load: {shape: box, size: [0.15, 0.15, 0.15], position: [0.0, 0.0], mass: 6.0}
  - name: stack/box-ahead
    goal: stack
    expect_plan: true
    scene:
      # a little farther: move forward, then drop (figure 7.3 a)
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.74, 0.0], mass: 6.0}
      crane_load: {shape: box, size: [0.15, 0.15, 0.15], position: [0.0, 0.0], mass: 6.0}
  - name: stack/box-left
    goal: stack
    expect_plan: true
    scene:
      # 45 deg to the left at 0.74 m: turn left, move forward, drop
      objects:
        - {shape: box, size: [0.15, 0.15, 0.15], position: [0.523, 0.523], yaw: 0.785398, mass: 6.0}
      crane_load: {shape: box, size: [0.15, 0.15, 0.15], position: [0.0, 0.0], mass: 6.0}
  - name: stack/two-boxes
    goal: stack
    expect_plan: true
    scene:
      # figure 7.3 b: the crane is empty; lift the box in front, turn left towards the other
      # one (45 deg to the left, its near side 30 cm from the robot's centre so the turn
      # clears it), drop
      objects:
        - {shape: box, size: [0.15, 0.15, 0.12], position: [0.34, 0.0], mass: 6.0}
        - {shape: box, size: [0.15, 0.15, 0.12], position: [0.2687, 0.2687], yaw: 0.785398, mass: 6.0}
