# The built-in kinematic simulator: rule-based outcomes and analytic ray casting in pure
# numpy (affexp.simulators.kinematic). No dynamics, so a whole collection runs in seconds;
# for tests, quick studies and debugging, with the DART plugin as the reference world.
name: kinematic

# Shared geometry; the values are affexp.simulators.spec.ScannerSpec / RobotSpec defaults,
# listed so that an override is easy to find. Keep them equal to spec.py.
scanner:
  rows: 180
  cols: 180
  elevation_top_deg: 60.0
  elevation_bottom_deg: -80.0
  azimuth_left_deg: 90.0
  azimuth_right_deg: -90.0
  max_range: 8.0
  noise_sigma: 0.0025        # m, Gaussian range noise as in MACSim (thesis 5.2)
  origin: [0.20, 0.0, 0.40]  # robot frame: front top of the body

robot:
  length: 0.45
  width: 0.33
  height: 0.47
  mass: 22.6
  magnet_ahead: 0.10         # body front face to the magnet axis (thesis 5.2)
  magnet_raised_z: 0.60      # magnet underside when the rope is up
  forward_distance: 0.40     # move-forward, thesis 5.5
  turn_angle_deg: 45.0       # turn-left / turn-right, thesis 5.5

# Rules (affexp/simulators/kinematic_rules.py).
# A pushed sphere ends this far ahead of the stopped robot's front (spheres "roll away").
roll_distance: 0.30
# The magnet axis must be at least this far inside a box's top face to lift it; closer to
# an edge the box counts as off-centre and nothing happens.
lift_margin: 0.02
# Turns are checked against boxes in steps of at most this; a blocked turn stops at the
# last free step.
turn_step_deg: 3.0
# Tension of a held load is mass * gravity.
gravity: 9.81
# Objects must lie within |x|, |y| <= world_half_size at reset (else a config error); one
# that leaves it during an action makes the outcome unstable.
world_half_size: 3.0
# sim_time advance per action (the recordings' timeline).
action_seconds: 1.0
