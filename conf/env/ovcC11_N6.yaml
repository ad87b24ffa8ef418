# @package _global_
# Overcooked-Large 11x11 map C, 6 agents: the spec's section 9.1 row (conf/env/_overcooked11.yaml).
defaults:
  - _overcooked11
  - _self_
env:
  name: ovcC11_N6
