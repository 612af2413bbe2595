# Thesis 7.3.1 "approaching objects": a desired final entity in which the lower-middle
# cells of the range image read small distances.
#
# Which cells: the scanner sits 0.40 m above the floor; rows 20-23 look 33-52 deg down
# and columns 13-16 look within 12 deg of straight ahead.
name: approach
description: >-
  Get close to an object: end with something 10-35 cm in front of the robot, straight
  ahead, within one forward move of the crane's magnet.
effect: []
entity:
  # the mean distance of that 4 x 4 block of cells must end below 0.50 m. Measured in DART
  # with a 15 cm box straight ahead: empty floor 0.60 m; box 10/20/30 cm from the front face
  # 0.49/0.38/0.46 m; 40/50 cm away 0.55/0.59 m (so a box one move away does not count).
  - {feature: "scan.mean[20:24,13:17]", reduce: mean, max: 0.50}
effect_id: null
# Ground truth: some object's nearest point is at most 0.45 m ahead of the robot's front.
success: {max_object_gap: 0.35, max_bearing_deg: 25.0}
