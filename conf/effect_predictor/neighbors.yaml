# The effect of the most similar training situations of the predicted class: the classifier
# says what kind of effect an action will have, the nearest instances of that class (in the
# action's standardised relevant entity features) how much and where, at full intensity
# (thesis 7.7: mean prototypes are too weak, medoids over-generalise).
name: neighbors
# Instances averaged. 1 copies the single most similar real effect; more smooth it (and
# weaken it again, towards the class mean). Chosen on the benchmark (docs/science.md).
n_neighbors: 1
# Search only the predicted class (false: all instances of the action).
within_class: true
# uniform or distance (inverse-distance weighted mean of the neighbours' effects).
weights: uniform
# What "most similar" means: "entity" - the classifier's inputs (ReliefF's relevant entity
# features); "effect" - the distances and sensor readings of the region the action changes
# (its relevant effect features), i.e. where things are where the action acts; "obstacles" -
# how much closer than usual each cell's closest return is (metres), so that two views are
# alike when things stand at the same places (e.g. for the turns only, through
# learn.action_effect_predictors).
space: entity
# "delta": next entity = entity + the neighbours' effect (the thesis' form); "target": the
# region the action changes takes the neighbours' resulting values (an entity really seen).
mode: delta
# When the classifier names the "nothing happened" class (learn.null_effect), predict no
# change at all instead of a neighbour's sensor noise: the planner's no-op pruning then drops
# the step (a step the classifier calls "nothing happens" is never part of a plan).
null_is_zero: true
# Sensor groups predicted as resulting values even in delta mode (e.g. [crane]: after a drop
# the rope carries nothing, after a lift the load's weight). [] keeps every feature a change.
target_groups: [crane]
# Weights of sensor groups' squared standardised differences in "most similar" (groups left
# out weigh 1, as in learn.group_weights). One crane feature against ~1 500 scan features
# hardly counts, so a box under an empty magnet can get a loaded crane's situation, where
# lift does nothing; {crane: 100} lets the tension decide first (the crane must be among
# the inputs, learn.always_relevant). null: every standardised feature weighs the same.
group_weights: null
# Feature names or patterns "most similar" is measured on instead of `space` (read whether
# ReliefF kept them or not), e.g. for drop alone ['scan.*[24:29,12:18]', crane.tension]:
# what stands under the magnet, and whether a box hangs from it. [] : `space` decides.
space_features: []
# Feature names or patterns predicted as resulting values, like target_groups (those among
# the action's relevant effect features). [] : only target_groups.
target_features: []
