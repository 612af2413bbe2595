# The learning phase (thesis section 6.2). The clusterer and classifier are their own
# config groups (clusterer=..., classifier=...).

# 6.2.1: an effect feature changed in an instance when |change| > 2 % of its maximum
# possible change (the feature layout's max_change) ...
change_threshold: 0.02
# ... and it is relevant to an action when it changed in >= 2 % of that action's instances.
instance_fraction: 0.02
# Not in the thesis: the maximum change of whole feature kinds in that rule only, e.g.
# {scan.min: 2.0} (metres). null: the layout's, i.e. the scanner's 8 m range for the
# distance features, so a distance change counts from 16 cm on (the thesis' rule).
relevance_max_change: null

# 6.2.2: the clustering distance is sum_g w_g * ||d_g||^2 / n_g over the sensor groups,
# each group normalised by its number of relevant features so the ~35 k scanner features
# do not drown the encoders and the crane; equal weights as in the thesis.
group_weights:
  scanner: 1.0
  encoders: 1.0
  crane: 1.0
# Not in the thesis: extra weights of feature kinds in that distance (e.g. scan.phi_hist:
# 0.25). Empty: every kind weighs 1, the thesis' measure.
kind_weights: {}

# Not in the thesis (affexp/learning/effect_classes.py): put the instances in which
# nothing changed - no encoder or crane change, at most this fraction of the relevant
# scanner features changed (2 % rule) - in class 0 before clustering the others; null
# clusters everything together, as the thesis does.
null_effect: null
# Not in the thesis: merge effect classes with fewer members into the nearest class
# (0: keep every class the clusterer makes).
min_class_size: 0
# Not in the thesis: ask the clusterer for at most (instances to cluster) / this many
# classes, so that a rare effect (110 lifts in 1 000 interactions) is split into a few
# classes the classifier can learn, not into 19 of half a dozen members each (null: the
# clusterer's own n_clusters, the thesis' k = 20 for every action).
instances_per_class: null
# Not in the thesis: "balanced" weighs every effect class equally when the classifier is
# fitted (sample weights n / (K n_class), for classifiers that take them; k-NN does not).
# Effect classes are very unequal - lift: ~880 "nothing happened" against ~110 lifts - and
# a plain SVM can then call nearly every box under the magnet "not lifted" (measured on
# seed 2's data: null-vs-lifted balanced accuracy 0.56 plain, 0.79 balanced; seeds 0/1
# 0.91-0.92 either way). null: the thesis' unweighted fit.
class_weight: null
# Not in the thesis: a classifier of its own for some actions, by name or as a config like
# conf/classifier/<name>.yaml, e.g. {lift: {name: knn, n_neighbors: 5, weights: distance}}.
# null: every action uses the classifier config group's (classifier=svm), as the thesis does.
action_classifiers: null

# Not in the thesis: sensor groups (scanner, encoders, crane) whose entity features are
# always among every action's relevant entity features, besides ReliefF's top n_features.
# ReliefF ranks ~35 k features from 20 samples per class and left the rope's tension - what
# tells a loaded crane from an empty one - out of lift's top 1 500 in 4 of 6 models
# measured (ranks 1 135-2 275). Either a list (every action) or per action, e.g.
# {lift: [crane], drop: [crane]} (null, not [], so that Hydra takes either form). null keeps
# ReliefF's choice alone, as the thesis does.
always_relevant: null
# Not in the thesis: an effect predictor of its own for some actions - a name, a config with
# a name, or keys laid over the effect_predictor group's config, e.g.
# {lift: {group_weights: {crane: 100}}} weighs the rope's tension in lift's "most similar"
# and leaves the moves' and turns' neighbours alone. null: every action uses effect_predictor.
action_effect_predictors: null

# Not in the thesis: learn from relation instances' left-right mirrors too
# (affexp/learning/mirror.py). The robot, its scanner and the physics are symmetric about
# its heading, so "turn-left did this here" also says what turn-right does in the mirrored
# scene: the mirror image of the scan (columns reversed, normals' longitude negated) and
# the encoders' rotation negated. Each mirrored instance is learned by the mirror action
# (turn-left <-> turn-right; move-forward, lift and drop are their own; sequences step by
# step), without simulating anything. true: every action's instances; a list: only those
# actions' (e.g. the turns; listed actions the dataset lacks are skipped); false: only what
# the robot did, as the thesis.
mirror: false

# 6.2.2: the effect prototype added to an entity to predict the next one: "mean" of the
# class, or "medoid" (the member closest to the mean). The thesis found the mean too weak
# (plans undershoot, 7.4.2) and the medoid prone to over-generalise (7.7).
prototype: mean

# 6.2.3: relevant entity features by ReliefF with the effect ids as labels.
relieff:
  # "20 samples from every class were randomly selected" (the fit uses only these).
  samples_per_class: 20
  # WEKA's ReliefF default number of nearest hits/misses.
  n_neighbors: 10
  # "The most relevant 1500 features, which correspond to 4.2 % of all features."
  n_features: 1500

# 6.2.4 evaluation (not in the thesis): fraction of each action's instances held out,
# stratified by effect class, to report accuracy; the kept classifier is refitted on all.
holdout: 0.25
# >= 2: stratified k-fold cross-validation instead of the holdout (slower, less noisy).
cv_folds: 0
