# @package _global_
# Overcooked-Rand 7x7 map C (micro-actions): the spec's section 8 row, a 40M budget.
defaults:
  - _overcooked7_micro
  - _self_
env:
  name: ovcCR7_micro
total_timesteps: 40000000
