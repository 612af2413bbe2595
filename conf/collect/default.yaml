# The interaction phase (thesis 6.1): in each random setting the robot perceives once,
# then runs every action once from that same initial state and records
# (entity, action, effect = after - before). This is the main job's size; `thesis.yaml`
# has the thesis' 1 000 instances per action and `debug.yaml` a few for tests.

# Number of settings = instances per action (before dropping unstable ones). The main job
# collects the thesis' 1 000 per action (6.1): with DART physics and the analytic scanner
# that is ~95 s on 2 cores, and the whole job (collect, learn, plan and execute the sample
# scenes) ~3 minutes. With 300 settings the model was clearly worse (lift and approach
# plans failed), so the smaller size is left to `collect.settings=300` or debug=tiny.
settings: 1000
# Settings per block: the unit of parallel work and of resuming (a kill loses at most one
# block per worker), one zarr shard per array. 25 settings are ~40 MB before compression
# (~2.5 MB after) at 180 x 180 rays and 35 k features, and give 40 blocks here (enough
# to keep 2 workers busy to the end). Fixed when a dataset's store is created: resuming
# keeps the store's block size.
chunk_size: 25
# Worker processes (one simulator and extractor each). The dataset does not depend on it.
workers: 2
# joblib (local processes) or ray (a Ray cluster, or a local Ray instance; pip install affexp[ray]).
backend: joblib
# ray.init address when backend=ray: null starts a local instance, "auto" joins this machine's cluster.
ray_address: null
# Instances replayed into the job's rerun recording (scan before, motion, scan after).
record_interactions: 10

# One object per setting (thesis 6.1: "a single object which differs in shape, size,
# position and orientation"), or none, and sometimes a box already on the crane.
sampler:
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
    # Side lengths, metres: comparable to the robot's 45 x 33 cm footprint, low enough
    # that a box shows in the lower grids only and two stacked boxes reach the centre
    # grids (thesis 7.3, stacking goal), and small enough to hang under the raised magnet.
    size:
      x: [0.12, 0.20]
      y: [0.12, 0.20]
      z: [0.10, 0.25]
    # kg. Boxes must block the robot (thesis 5.3): in DART a box slides under the wheels'
    # 20 N push only below 2.5 kg (plugins/affexp-dart/.../dart.yaml, drive.wheel_torque).
    mass: [5.0, 7.0]
  sphere:
    # Diameter, metres, and mass, kg: light enough to roll away when pushed (thesis 5.3).
    diameter: [0.10, 0.30]
    mass: [0.5, 2.0]
  crane_load:
    # The box already on the crane: at most 18 cm long so it hangs clear of the body
    # (the magnet axis is 10 cm in front of it), at most 20 cm tall so a box can stand
    # under it; as heavy as floor boxes, so tension means "a box is held".
    size:
      x: [0.10, 0.18]
      y: [0.10, 0.18]
      z: [0.10, 0.20]
    mass: [5.0, 7.0]
  # Scenes the simulator rejects (overlap with the body, with the hanging load) are
  # redrawn; this many failures in a row for one setting is a config error.
  max_resample: 100
