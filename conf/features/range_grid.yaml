# The thesis' perception (section 5.4, figure 5.4): a range-image grid with distance and
# normal-histogram features per cell, plus the encoders and the rope tension.
name: range_grid
# Cells of the uniform grid (rows, cols) - the thesis' 30 x 30. Must divide the
# (down-scaled) range image: 180 x 180 rays give 6 x 6 rays per cell.
grid: [30, 30]
# Block-average the range image by this factor first, to reduce noise (thesis 5.4).
# 1 keeps the 6 x 6 rays per cell that 18-bin normal histograms need.
downscale: 1
# Bins of the latitude (phi, [-90, 90] deg) and longitude (theta, (-180, 180] deg)
# histograms of each cell's normals: 18 + 18 as in the thesis (10 and 20 deg wide).
phi_bins: 18
theta_bins: 18
# A cell with fewer valid normals than this has all-zero histograms: a handful of
# normals along a silhouette is noise, not shape.
min_normals: 3
# Maximum possible change of the scalar features: the 2 % relevance rule and the 5 %
# goal tolerance are fractions of it. The thesis' 5 % tolerance was ~8 cm and 2.25 deg,
# i.e. 1.6 m and 45 deg. Tension: the weight of the heaviest liftable box of the default
# scene sampler (conf/collect: boxes of 5-7 kg, heavy enough to block the robot in DART;
# 7 kg x 9.81 = 69 N -> 70 N); keep it in step with the sampler's box masses.
# (Distance features use the scanner's max_range, histogram bins 1.0.)
max_change:
  translation: 1.6
  rotation: 0.7853981633974483  # pi / 4 to full precision, so the layout equals the code default
  tension: 70.0
# Relative range jump per pixel between neighbours taken as a depth discontinuity (a
# silhouette): such pixels get no normal. 0.3 never cuts the grazing floor of the default
# scanner, yet cuts an object 30 % (60 % at normal_step 2) nearer than what is behind it.
depth_jump: 0.3
# Normals within this angle of vertical (floor, box tops) have no longitude and count in
# the phi histogram only, so range noise does not scatter the floor over theta bins.
pole_deg: 10.0
# Neighbour distance (pixels) of the finite differences a normal is built from. 2 halves
# the tilt 0.25 cm range noise gives floor normals in the bottom rows (points there are
# millimetres apart; median tilt 15.4 deg at 1, 7.9 at 2) at the cost of one more pixel
# lost along each silhouette.
normal_step: 2
# Edge-aware 5 x 5 averaging of the ranges before normals are formed (1 = off). The thesis
# down-scales its range images "to reduce the noise" (5.4); without it the 0.25 cm range
# noise tilts normals of near surfaces by tens of degrees and about a third of all
# histogram features count as "changed" (2 % rule) even in instances where nothing moved.
smooth: 5
