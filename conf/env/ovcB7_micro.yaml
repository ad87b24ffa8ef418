# @package _global_
# Overcooked 7x7 map B (micro-actions): the spec's section 8 row, 4 episodes per iteration.
defaults:
  - _overcooked7_micro
  - _self_
env:
  name: ovcB7_micro
train:
  train_freq: 4
algo:
  c_target_update_freq: 16
