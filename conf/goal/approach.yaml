# Thesis 7.3.1 "approaching objects": a desired final entity in which the lower-middle
# cells of the range image read small distances.
#
# Which cells: the scanner sits 0.40 m above the floor; rows 19-22 look 29-47 deg down
# and columns 13-16 look within 12 deg of straight ahead. On an empty floor these cells
# read 0.66 m on average; an object of 15-30 cm whose front is 10-35 cm ahead of the
# robot's front brings the average to 0.34-0.52 m; at 50 cm or more it stays above 0.6 m.
name: approach
description: >-
  Get close to an object: end with something 10-35 cm in front of the robot, straight
  ahead, within one forward move of the crane's magnet.
effect: []
entity:
  # the mean distance of that 4 x 4 block of cells must end below 0.55 m
  - {feature: "scan.mean[19:23,13:17]", reduce: mean, max: 0.55}
effect_id: null
# Ground truth: some object's nearest point is at most 0.45 m ahead of the robot's front.
success: {max_object_gap: 0.45, max_bearing_deg: 25.0}
