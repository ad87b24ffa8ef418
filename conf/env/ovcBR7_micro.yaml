# @package _global_
# Overcooked-Rand 7x7 map B (micro-actions): the spec's section 8 row, a 40M budget, 4 episodes per iteration.
defaults:
  - _overcooked7_micro
  - _self_
env:
  name: ovcBR7_micro
total_timesteps: 40000000
train:
  train_freq: 4
