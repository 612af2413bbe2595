# Thesis 7.3.1 "approaching objects": the lower-middle cells of the range image come to
# read small distances - the robot got close to something in front of it.
#
# Written as a desired total effect (thesis 7.1, form 2) on the closest range of each cell
# looking at the floor 0.1-0.45 m ahead of the front face within 24 deg of straight ahead
# (rows 20-27 look 38-76 deg down, columns 11-18 cover +-24 deg): some cell must come at
# least 15 cm closer than at the start. Measured in DART from an empty start: a 10-20 cm box
# or a 10-16 cm ball 5-35 cm ahead (bearing <= 20 deg) changes the closest such cell by
# -0.15 to -0.25 m, one 40 cm away by -0.11 to -0.14 m, one 60 cm away or 30 deg aside not
# at all; turning or driving over the empty floor changes nothing.
#
# The earlier form - a final mean of scan.mean[20:24,13:17] below 0.50 m - looked within
# +-12 deg only and ended the benchmark's witnesses at 0.40-0.50 m against 0.60 m for the
# empty floor, so a prediction error of a few centimetres decided every plan.
name: approach
description: >-
  Get close to an object: drive or turn so that something 5-35 cm in front of the robot,
  within about 20 deg of straight ahead, comes into the lower-middle part of the view.
effect:
  - {feature: "scan.min[20:28,11:19]", reduce: min, max: -0.15}
entity: []
effect_id: null
# Ground truth: some object's nearest point is at most 0.35 m from the middle of the
# robot's front face, its centre within 25 deg of the heading.
success: {max_object_gap: 0.35, max_bearing_deg: 25.0}
