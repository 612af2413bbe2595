# Thesis 7.3.1 "stacking objects": a decrease of the distances in the centre of the range
# image, which only a stack of two boxes right in front can cause.
#
# Which cells: rows 17-20 look 19-38 deg down, columns 12-17 within 18 deg of straight
# ahead. Dropping a 15-20 cm box onto another one under the magnet lowers their mean
# distance by 0.36-0.83 m; dropping it onto the floor leaves them unchanged. The rope
# tension term (the load is released) keeps "drive up to a tall box" from counting as a
# stack: driving changes the centre cells but not the tension.
name: stack
description: >-
  Put the object hanging from the crane on top of another box: release the load (tension
  falls by at least 4 N) where the centre of the view becomes at least 25 cm closer.
effect:
  - {feature: "scan.mean[17:21,12:18]", reduce: mean, max: -0.25}
  - {feature: crane.tension, max: -4.0}
entity: []
effect_id: null
# Ground truth: an object rests on top of another one at the end.
success: {stacked: true, z_tolerance: 0.03}
