# collect/sampler=single_object - one object per setting (thesis 6.1: "a single object
# which differs in shape, size, position and orientation"), or none, and sometimes a box
# already on the crane.
name: single_object
# Shape of the setting's object. The thesis uses boxes and spheres (5.3); 10 % of
# settings are empty so that "nothing in front" is a seen entity (the free-space
# move-forward of thesis 7.3, figure 7.2 c). Must sum to 1.
p_box: 0.45
p_sphere: 0.45
p_empty: 0.10
# Share of boxes placed under the magnet (magnet_zone) rather than anywhere in the area.
# Uniformly in 1.2 x 1.2 m barely 1 box in 300 is liftable, the thesis' "lifts were
# rare" (7.7); with 0.35 about 1 setting in 7 has a liftable box, so lift gets positive examples.
p_under_magnet: 0.35
# Settings that start with a box hanging from the magnet, so that drop has something
# to drop (alone, on a box: stacking, or on a sphere: falls off; thesis 7.3).
p_crane_loaded: 0.25
# Object centres, robot frame (x forward from the body centre, y left), metres. The
# thesis' 1.2 m x 1.2 m square in front of the robot (6.1), starting just beyond the
# body's front face (x = 0.225 m); samples that overlap the body are rejected by the
# simulator and resampled. yaw_deg: boxes only; [-45, 45] covers every orientation
# because box length and width are drawn from the same range.
area:
  x: [0.25, 1.45]
  y: [-0.60, 0.60]
  yaw_deg: [-45.0, 45.0]
# Where "under the magnet" boxes go: the magnet axis is at x = 0.325 m, y = 0 (10 cm in
# front of the body, thesis 5.2). Centres 0.31-0.37 m keep a 12-20 cm box's top face
# under the axis while clearing the body front; the small yaw keeps its near edge off
# the body.
magnet_zone:
  x: [0.31, 0.37]
  y: [-0.04, 0.04]
  yaw_deg: [-10.0, 10.0]
box:
  # Side lengths, metres: comparable to the robot's 45 x 33 cm footprint and small
  # enough to hang under the raised magnet. Heights stay at most 15 cm so that two
  # stacked boxes (>= 20 cm) look unlike any single one (thesis 7.3: "the height of boxes
  # is within a range that falls only onto lower grids"); measured in DART, the cells
  # that see the top of whatever stands under the magnet read >= 0.27 m over a 15-16 cm
  # box and <= 0.22 m over a 10 + 10 cm stack (conf/goal/stack.yaml).
  size:
    x: [0.12, 0.20]
    y: [0.12, 0.20]
    z: [0.10, 0.15]
  # kg. Boxes must block the robot (thesis 5.3): in DART a box slides under the wheels'
  # 20 N push only below 2.5 kg (plugins/affexp-dart/.../dart.yaml, drive.wheel_torque).
  mass: [5.0, 7.0]
sphere:
  # Diameter, metres, and mass, kg: light enough to roll away when pushed (thesis 5.3),
  # and no taller than a box, so that a ball under the magnet never looks like a stack.
  diameter: [0.10, 0.16]
  mass: [0.5, 2.0]
crane_load:
  # The box already on the crane: at most 18 cm long so it hangs clear of the body
  # (the magnet axis is 10 cm in front of it), as low as floor boxes (see box.size) so a
  # box can stand under it; as heavy as floor boxes, so tension means "a box is held".
  size:
    x: [0.10, 0.18]
    y: [0.10, 0.18]
    z: [0.10, 0.15]
  mass: [5.0, 7.0]
# Scenes the simulator rejects (overlap with the body, with the hanging load) are
# redrawn; this many failures in a row for one setting is a config error.
max_resample: 100
# Sequence behaviours tried in every setting after the five actions, each one relation
# instance of the whole sequence (affexp/simulators/behaviours.py); [] in the thesis.
sequences: []
