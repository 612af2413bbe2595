# k-nearest neighbours (scikit-learn KNeighborsClassifier) on the raw relevant entity features.
name: knn
# Small classes (a few lifted instances) need a small k to be predicted at all.
n_neighbors: 5
# Closer neighbours count more.
weights: distance
