# A Gaussian mixture (scikit-learn GaussianMixture) on the group-weighted effect columns.
# Components that win no instance are dropped like empty k-means clusters.
name: gaussian_mixture
# Same number of effect classes as the thesis (section 6.2.2).
n_components: 20
# With ~3500 relevant effect features a full covariance per class cannot be estimated from
# 1000 instances; a diagonal one can.
covariance_type: diag
# Regularises the variances of features that never change within a class.
reg_covar: 1.0e-6
# k-means initialisation, then EM.
init_params: kmeans
max_iter: 100
# null: the run's seed (derived per action) is used.
random_state: null
