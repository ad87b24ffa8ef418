# @package _global_
# Overcooked 7x7 map C (micro-actions): the spec's section 8 row, target synced every 16 episodes.
defaults:
  - _overcooked7_micro
  - _self_
env:
  name: ovcC7_micro
algo:
  c_target_update_freq: 16
