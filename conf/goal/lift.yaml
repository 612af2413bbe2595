# Thesis 7.3.1 "lifting objects": the crane's rope tension goes up by about an object's
# weight. Written as a desired total effect so that it holds whatever the unloaded reading.
name: lift
description: >-
  Pick an object up with the crane's magnet: the rope tension must rise by at least 4 N
  (the weight of 0.4 kg). Only a box can be lifted, and only from right under the magnet,
  so the plan usually moves or turns the robot first.
effect:
  - {feature: crane.tension, min: 4.0}
entity: []
effect_id: null
# Ground truth: the magnet holds an object at the end.
success: {holding: true, shapes: [box]}
