# A random forest (scikit-learn RandomForestClassifier); needs no input scaling.
name: random_forest
n_estimators: 200
# Grow trees fully; the forest averages their variance away.
max_depth: null
# sqrt(1500) ~ 39 features tried per split.
max_features: sqrt
# Single-threaded: jobs of a sweep run in parallel already.
n_jobs: 1
# null: the run's seed (derived per action) is used.
random_state: null
