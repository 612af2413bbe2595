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
# Ground-truth check for the execute stage (affexp/execution/outcomes.py): the robot really
# travelled at least 1.0 m (the goal is on the translation encoder, so the thesis' detours
# around a box - turn, forward x3, turn back: 0.85 m ahead - count), got at least 0.5 m
# ahead along its start heading, ends within 10 deg of it, and no move-forward was blocked
# (made less than half its 40 cm).
success: {min_distance_travelled: 1.0, min_forward_displacement: 0.5, max_heading_change_deg: 10.0,
          blocked_fraction: 0.5}
