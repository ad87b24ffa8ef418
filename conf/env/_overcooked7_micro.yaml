# @package _global_
# Overcooked 7x7 micro-action rows (spec section 8): the 7x7 rows with larger actors.
defaults:
  - _overcooked7
  - _self_
algo:
  actor_mlp: [128, 64]
  actor_rnn: 64
