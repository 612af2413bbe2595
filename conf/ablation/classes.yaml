# @package _global_
# Ablation (docs/science.md): effect classes with a "nothing happened" class and no
# classes of a handful of outliers (affexp/learning/effect_classes.py), each class
# weighing the same in the classifier's fit (learn.class_weight).
learn:
  null_effect: 0.002
  min_class_size: 10
  instances_per_class: 30
  class_weight: balanced
ablation:
  name: classes
