# The thesis' clusterer (section 6.2.2): Lloyd's k-means, one run, means initialised at
# randomly chosen samples (random points leave almost every effect in one cluster).
# Empty clusters are dropped and ids renumbered, so an action may get fewer than 20 classes.
name: kmeans
# 20 effect classes per action, as in the thesis.
n_clusters: 20
# Lloyd iterations; 1000 effects x ~3500 relevant features converge in tens of iterations.
max_iter: 300
# Stop when the squared centre shift is below tol x mean feature variance (scikit-learn's rule).
tol: 1.0e-4
# Only "samples" (the thesis' initialisation).
init: samples
# null: the run's seed (derived per action) is used.
random_state: null
