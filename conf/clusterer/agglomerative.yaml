# Hierarchical clustering (scikit-learn AgglomerativeClustering) on the same group-weighted
# effect columns; deterministic, no seed. Memory grows with instances^2 (1000 per action: fine).
name: agglomerative
# Same number of effect classes as the thesis (section 6.2.2).
n_clusters: 20
# Ward merges the pair that least increases within-class variance - the k-means objective,
# so classes are comparable with clusterer=kmeans.
linkage: ward
