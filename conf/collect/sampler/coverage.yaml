# collect/sampler=coverage (affexp/collection/coverage.py): the same world as
# single_object - the same sizes, masses and 1.2 x 1.2 m area - but the robot also tries
# its actions where they meet objects, which the thesis' uniform settings rarely give
# (thesis 7.7: "an object could actually be lifted in very few interactions"; "the
# interactions should also include environments with multiple objects").
name: coverage
# Settings with no, one or two objects. Empty settings teach "nothing in front"; two
# objects teach that one object's effect does not depend on a second one elsewhere.
n_objects: {none: 0.08, one: 0.62, two: 0.30}
# Each object is a box with this probability, else a sphere (also under the magnet, so
# that lift learns that a ball there is not lifted).
p_box: 0.5
# Where each object goes: anywhere in the area (the thesis' settings); right under the
# magnet (lift and drop act on it); or where one action - a move forward, a turn left or
# right, chosen uniformly - would bring it under the magnet, so that the entity a planner
# predicts after that action has been seen as a real start.
placement: {area: 0.5, magnet: 0.25, one_action: 0.25}
# Sequence behaviours tried in every setting after the five actions, each as one relation
# instance (entity, sequence, effect of the whole sequence; affexp/simulators/behaviours.py,
# thesis 4.3), e.g. [turn-left+move-forward, move-forward+move-forward]. They are learned like
# actions and planned with in one step, so the planner predicts their effect from a real
# entity instead of chaining predictions. The one_action placement then also puts objects
# where a sequence brings them under the magnet. [] tries the five actions only.
sequences: []
# An object placed for a bare turn stands clear of the circle the body's corners sweep
# (affexp/collection/coverage.py, TURN_GAP): without it most boxes placed there overlap the
# front corner, the setting is drawn again, and a turn brought a box under the magnet in 3-5
# of 1 000 settings (12-14 with it, seed 0). Measured with method=affexp, 3 seeds
# (docs/science.md, "Boxes beside the robot"): turn-then-lift scenes 4 -> 8 of 12, but
# right decisions on the development set 75.6 -> 73.7 % (+5 on two seeds; on seed 1 lift
# fell to 24 %, the rope's tension left out of lift's features) and approach negatives with
# a plan 7 -> 20 %; so off.
turn_clearance: false
# A box hangs from the crane (drop has something to drop) ...
p_crane_loaded: 0.30
# ... and then the first object goes under the magnet with this probability, so that drop
# meets boxes (stacking), spheres (the load falls off) and the floor alike.
loaded_under_magnet: 0.5
# Yaw of an object placed by the magnet, relative to the robot's heading there, degrees:
# up to 30 deg keeps a 12-20 cm box's top face under the magnet axis once its near side
# clears the body's front face (affexp/simulators/placement.py: under_magnet).
magnet_yaw_deg: 30.0
area:
  x: [0.25, 1.45]
  y: [-0.60, 0.60]
  yaw_deg: [-45.0, 45.0]
# Sizes and masses: single_object's (see the reasons there).
box:
  size:
    x: [0.12, 0.20]
    y: [0.12, 0.20]
    z: [0.10, 0.15]
  mass: [5.0, 7.0]
sphere:
  diameter: [0.10, 0.16]
  mass: [0.5, 2.0]
crane_load:
  size:
    x: [0.10, 0.18]
    y: [0.10, 0.18]
    z: [0.10, 0.15]
  mass: [5.0, 7.0]
max_resample: 100
