# @package _global_
# Overcooked 7x7 map B: the spec's section 9.1 row (conf/env/_overcooked7.yaml).
defaults:
  - _overcooked7
  - _self_
env:
  name: ovcB7
