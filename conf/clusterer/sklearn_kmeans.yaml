# scikit-learn's KMeans: k-means++ initialisation and several restarts - the better
# optimiser, for comparison with the thesis' single sample-initialised run (clusterer=kmeans).
name: sklearn_kmeans
# Same number of effect classes as the thesis (section 6.2.2).
n_clusters: 20
# k-means++ spreads the initial means, avoiding the one-big-cluster failure the thesis warns of.
init: k-means++
# Restarts; the lowest-inertia run is kept.
n_init: 10
max_iter: 300
# null: the run's seed (derived per action) is used.
random_state: null
