# @package _global_
# Overcooked-Rand 7x7 map B: the spec's section 9.1 row, a 40M budget.
defaults:
  - _overcooked7
  - _self_
env:
  name: ovcBR7
total_timesteps: 40000000
