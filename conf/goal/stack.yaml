# Thesis 7.3.1 "stacking objects": the robot perceives two stacked boxes right in front -
# something that no single box or sphere of the world can show.
#
# Written as a desired final entity (thesis 7.1, form 3) rather than the thesis' decrease
# of the centre cells (form 2), for two reasons measured in DART (affexp scanner 0.40 m up,
# 0.20 m ahead of the body centre):
# * the stack of figure 7.3 b (lift the box in front, turn, drop it on the other) starts
#   with a box in front and ends with a stack in front: its total effect on any block of
#   cells is small, and its total effect on the tension is zero (+w on lift, -w on drop);
# * a stack right under the magnet sits below and just in front of the scanner, where the
#   centre cells (rows 17-20) look over it: a 10 + 10 cm stack there does not change them.
# Which cells: rows 24-28 look 53-76 deg down, columns 12-17 within 18 deg of straight
# ahead, i.e. at the top of whatever stands under the magnet. Their mean range is 0.45 m
# over the empty floor, >= 0.27 m over any single box of the world (boxes and spheres are
# at most 15-16 cm tall, conf/collect/default.yaml - the thesis' "the height of boxes is
# within a range that falls only onto lower grids") and <= 0.22 m over a stack of two
# (>= 20 cm). The tension term says the load was let go: a box still on the crane hangs
# above the scanner and does not count.
name: stack
description: >-
  Put a box on top of another one right in front of the robot and let go of it: the
  cells that look at the top of whatever stands under the magnet read at most 0.25 m,
  and nothing hangs from the crane (tension at most 5 N).
effect: []
entity:
  - {feature: "scan.mean[24:29,12:18]", reduce: mean, max: 0.25}
  - {feature: crane.tension, max: 5.0}
effect_id: null
# Ground truth: an object rests on top of another one at the end.
success: {stacked: true, z_tolerance: 0.03}
