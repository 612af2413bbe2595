# Thesis 7.3.1 "overcoming obstacles": drive about 1.2 m forward and end with the same
# heading. Written as a desired total effect on the two encoder features.
name: advance
description: >-
  Drive about 1.2 m forward (three unobstructed forward moves) and finish facing the
  same way as at the start; an obstacle in the way has to be turned around or lifted.
effect:
  # 1.2 m +/- 0.08 m (the default tolerance, 5 % of the translation's 1.6 m maximum change)
  - {feature: encoder.translation, target: 1.2}
  # heading unchanged, +/- 0.039 rad = 2.25 deg (5 % of the 45 deg maximum change)
  - {feature: encoder.rotation, target: 0.0}
entity: []
effect_id: null
# Ground-truth check for the execute stage (its owner defines how it is read): the robot
# really moved at least 1.0 m along its start heading and turned by less than 10 deg.
success: {min_forward_displacement: 1.0, max_heading_change_deg: 10.0, blocked_fraction: 0.5}
