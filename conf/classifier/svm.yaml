# The thesis' classifier (section 6.2.4): an SVM from the relevant entity features to the
# effect id, one per action. Inputs are standardised first (distances in metres and
# histogram frequencies in [0, 1] would otherwise weigh very differently in the kernel).
name: svm
# RBF kernel; scikit-learn SVC defaults otherwise (multi-class one-vs-one).
kernel: rbf
C: 1.0
# scale: 1 / (n_features x variance), i.e. 1 / 1500 on standardised inputs.
gamma: scale
# Effect classes are very unequal in size (lift: one big "no effect" class); null keeps
# the thesis' plain SVM, "balanced" reweights rare effects.
class_weight: null
