# Multinomial logistic regression on standardised inputs (affexp's pipeline around
# scikit-learn LogisticRegression): a linear baseline for the SVM.
name: logistic_regression
# Inverse L2 strength; 1500 features and ~1000 instances per action need some regularisation.
C: 1.0
# lbfgs may need more than the default 100 iterations on 1500 standardised features.
max_iter: 1000
