# @package _global_
# BoxPushing 8x8 (micro-actions): the spec's section 8 row, 32 episodes per iteration.
defaults:
  - _boxpushing
  - _self_
env:
  name: bp8_micro
train:
  train_freq: 32
algo:
  c_target_update_freq: 128
