# @package _global_
# Overcooked 7x7 map A (micro-actions): the spec's section 8 row, target synced every 8 episodes.
defaults:
  - _overcooked7_micro
  - _self_
env:
  name: ovcA7_micro
algo:
  c_target_update_freq: 8
