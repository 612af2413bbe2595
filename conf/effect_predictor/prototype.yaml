# The thesis' prediction (sections 6.2.2 and 7.2): the effect of an action on an entity is
# the prototype of the effect class the classifier predicts (learn.prototype: mean or medoid).
name: prototype
