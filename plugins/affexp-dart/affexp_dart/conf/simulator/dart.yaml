# The DART physics simulator (plugin affexp-dart). Every number the plugin uses is here;
# the code holds none of its own (DartSimulator() starts from this very file). Geometry
# shared with the kinematic simulator (body size, mass, magnet position, scanner pose and
# sweep) repeats affexp.simulators.spec's defaults, and a test keeps the two equal.
name: dart

scanner:
  # "dart": DART ray casting, the reference. "analytic": vectorised ray-primitive
  # intersection in numpy (affexp.simulators.raycast), 30-50x faster and checked against
  # "dart" by the plugin's tests (>= 99.9 % of rays within 1 mm, none beyond 2 cm; on the
  # test scenes they agree to 1e-14 m). The default is "analytic" because the DART scanner
  # costs one Python->C++ call per ray (~70 ms a 180x180 scan, ~190 ms an interaction) and
  # would make the 5 000-instance thesis collection take ~16 min instead of ~2; select
  # `simulator.scanner.backend=dart` to scan with the reference.
  backend: analytic
  # Detector the "dart" backend casts rays with (the physics' ODE detector cannot).
  # "dart": DART's own, exact for boxes and spheres (agrees with "analytic" to 1e-14 m)
  # and ~1.2x faster than "bullet", which works in float32 with rounded box edges: on
  # five test scenes 0.02-0.04 % of its rays graze a silhouette differently (up to 7.8 m).
  ray_detector: dart
  # Shared geometry: the values are affexp.simulators.spec.ScannerSpec defaults, listed so
  # that `simulator.scanner.rows=90` works as an override. The plugin's tests check that
  # they equal spec.py, so the kinematic simulator and this one see the same rays.
  rows: 180
  cols: 180
  elevation_top_deg: 60.0
  elevation_bottom_deg: -80.0
  azimuth_left_deg: 90.0
  azimuth_right_deg: -90.0
  max_range: 8.0               # m, the SICK LMS 200's range (thesis 5.2)
  noise_sigma: 0.0025          # m, Gaussian range noise as in MACSim (thesis 5.2); 0 for exact tests
  origin: [0.20, 0.0, 0.40]    # robot frame: front top of the body

# KURT3D and its crane: RobotSpec defaults (spec.py, checked by the tests, as above).
robot:
  length: 0.45
  width: 0.33
  height: 0.47
  mass: 22.6                   # kg, wheels, casters and magnet included
  magnet_ahead: 0.10           # body front face to the magnet axis (thesis 5.2)
  magnet_raised_z: 0.60        # magnet underside when the rope is up
  forward_distance: 0.40       # move-forward, thesis 5.5
  turn_angle_deg: 45.0         # turn-left / turn-right, thesis 5.5

physics:
  # s. 5 ms gives the same action outcomes as 1 ms (< 0.15 cm, < 0.1 deg on every scene of
  # tests/benchmarks/bench_dart.py) in a fifth of the steps.
  time_step: 0.005
  gravity: 9.81
  # ODE is the only detector on which sphere-wheel contacts rolled cleanly (FCL stalled
  # the wheels, DART's own detector missed cylinder contacts). Rays: scanner.ray_detector.
  detector: ode
  # After every action the wheels brake and the crane holds for this long, so the robot
  # and boxes come to rest and the rope tension is read from a still magnet.
  settle_time: 0.3
  # reset() lets the freshly built scene sit this long so contacts are established
  # before the first scan (objects are placed touching the floor, so nothing falls).
  reset_settle_time: 0.1
  # Square floor of +-world_half_extent metres; an object beyond it has "left the world".
  world_half_extent: 5.0
  # Time constant (s) of a rolling ball's slowing down. DART has no rolling resistance;
  # without it a pushed sphere would roll for ever. 0.5 s: a ball let go at the robot's
  # 0.2 m/s rolls on ~10 cm, "spheres roll away" (thesis 5.3) and come to rest.
  rolling_time: 0.5

  friction:
    # DART combines two surfaces' coefficients by taking the smaller one.
    floor: 1.0
    wheel: 1.0      # rubber on floor: wheels stall rather than slip when blocked
    caster: 0.0     # frictionless ball casters carry weight but never steer
    body: 0.3       # smooth metal skin: a box hit off-centre can deflect the robot
    object: 0.8     # box/sphere on floor: a box needs 0.8 m g to slide (see drive.wheel_torque)
    magnet: 0.8

  drive:
    # Two driven sphere wheels on the body's lateral axis plus two frictionless ball
    # casters (front and rear): a true differential drive, so the encoders' wheel
    # difference is the real heading change and the robot turns about its centre like
    # the six-wheel KURT3D does. (Skid-steering six wheels would over-read rotation by
    # ~35 %; cylinder wheels lost contact on every detector.)
    wheel_radius: 0.05
    wheel_mass: 0.6
    track: 0.23            # wheel centres 11.5 cm either side: spheres stay inside the 33 cm body
    clearance: 0.04        # body underside above the floor; body height stays spec.robot.height
    caster_radius: 0.02
    caster_mass: 0.05
    caster_x: 0.18         # front and rear casters, 4.5 cm inside the body's ends
    # Torque limit per wheel (N m). 2 x 0.5 / 0.05 = 20 N of push: a box slides only if
    # 0.8 * m * g < 20 N, i.e. m < 2.5 kg, and the robot's momentum at cruise speed shoves
    # a 5 kg box ~2 cm before the wheels stall. So boxes of >= 5 kg block the robot
    # (thesis 5.3) while a sphere, which only has to roll, is pushed away; the robot
    # alone can still accelerate at 0.9 m/s^2.
    wheel_torque: 0.5
    speed: 0.2             # cruise speed of move-forward (m/s): slow enough to stop at a box
    turn_wheel_speed: 0.1  # wheel rim speed while turning in place (m/s)
    accel: 0.5             # speed ramp (m/s^2): below what 20 N gives 22.6 kg plus a 10 kg load
    heading_gain: 2.0      # rad/s of correction per rad of odometric heading error
    slow_down: 0.05        # last metres (or rim metres) over which the command ramps down
    min_speed: 0.02        # ramp floor so the target is reached, not approached forever
    move_time_limit: 4.0   # s; a free 40 cm takes ~2.7 s
    turn_time_limit: 4.0   # s; a free 45 deg takes ~1.8 s
    # A move or turn ends early when the wheels' rims travelled less than stall_distance
    # in stall_time (blocked by a box): the thesis' "obstructed" outcome, without waiting
    # for the time limit.
    stall_time: 0.4
    stall_distance: 0.003
    # A move or turn is done when the rims are this close to their target travel (0.2 mm;
    # 0.1 deg of heading for a turn).
    stop_tolerance: 0.0002

  crane:
    magnet_size: [0.08, 0.08, 0.03]   # flat plate, 8 x 8 cm, 3 cm thick
    magnet_mass: 0.3
    # m/s of rope. 0.5 gave the same lift and stacking outcomes as 0.3 (to 1 mm) in 30 %
    # less simulated time.
    lower_speed: 0.5
    raise_speed: 0.5
    # Rope acceleration (m/s^2). Easing down at a leaves (1 - a/g) of the hanging weight
    # on the rope, which must stay above touch_ratio until the magnet really touches.
    accel: 2.5
    stop_tolerance: 0.0005 # m short of the top at which raising is done (then held at 0)
    # The rope can pull up hard but push down only gently: a servo allowed to push down
    # hard jacks the robot into the air. 400 N lifts any box a 22.6 kg robot can carry.
    lift_force: 400.0
    push_force: 2.0
    # Contact is "the tension fell below this fraction of the hanging weight" (thesis 5.5).
    touch_ratio: 0.5
    # The rope pays out this much more than reaching the floor needs, so that the floor
    # (not the rope's end stop) is what stops an empty magnet, and the tension falls.
    slack: 0.01
    # A box is attached when the magnet's axis is over its top face shrunk by this margin
    # (so "off-centre" means the axis misses the face by less than the margin), the face
    # is within tilt_deg of horizontal and within attach_gap of the magnet's underside.
    attach_margin: 0.02
    attach_tilt_deg: 10.0
    attach_gap: 0.01
    time_limit: 4.0        # s, for each of lowering and raising
    # The rope's position gain (1/s) when holding or raising to the top.
    hold_gain: 10.0

  stability:
    # An action whose state crosses any of these is reported unstable, never as a result.
    max_linear_speed: 10.0     # m/s; nothing here moves faster than ~1 m/s
    max_angular_speed: 60.0    # rad/s; a wheel at 0.2 m/s turns at 4 rad/s
    max_tilt_deg: 45.0         # the robot's roll or pitch: it has tipped over
    check_every: 20            # physics steps between checks (NaNs persist, so none are missed)
