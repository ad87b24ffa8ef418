# @package _global_
# BoxPushing 6x6 (macro-actions): the spec's section 9.1 row (conf/env/_boxpushing.yaml).
defaults:
  - _boxpushing
  - _self_
env:
  name: bp6
