# @package _global_
# BoxPushing 6x6 (micro-actions): the spec's section 8 row (conf/env/_boxpushing.yaml).
defaults:
  - _boxpushing
  - _self_
env:
  name: bp6_micro
