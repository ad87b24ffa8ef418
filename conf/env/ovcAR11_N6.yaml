# @package _global_
# Overcooked-Large-Rand 11x11 map A, 6 agents: the spec's section 9.1 row (conf/env/_overcooked11.yaml).
defaults:
  - _overcooked11
  - _self_
env:
  name: ovcAR11_N6
